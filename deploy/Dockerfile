# pedonav's container image. Build from the repository root:
#   docker build -f deploy/Dockerfile -t pedonav .
#   podman build --format docker -f deploy/Dockerfile -t pedonav .   (docker format keeps HEALTHCHECK)
# Run with API keys (the server refuses 0.0.0.0 without them) and a volume for the database:
#   docker run -p 8080:8080 -v pedonav-data:/data -e PEDONAV_API_KEYS=app:<key of 16+ chars> pedonav
# deploy/README.md has the rest; deploy/test-container.sh builds and runs this file in CI.

# Build stage: the Debian -dev packages pedonav needs to build its binary (scripts/install-deps.sh
# lists these plus the test tools; CI builds this image, so a package missing here fails there).
FROM debian:bookworm-slim AS build
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ARG JOBS=2
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      g++ cmake ninja-build pkg-config \
      libeigen3-dev nlohmann-json3-dev libcli11-dev \
      libsqlite3-dev libpq-dev libcpp-httplib-dev libssl-dev zlib1g-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DPEDONAV_BUILD_TESTS=OFF -DPEDONAV_BUILD_BENCHMARKS=OFF \
 && cmake --build /build -j"${JOBS}" \
 && cmake --install /build --prefix /opt/pedonav --strip \
 && /opt/pedonav/bin/pedonav --help >/dev/null
# The runtime packages are those owning the shared libraries the binary loads (ldd, dpkg -S), so
# a library added to the build (OpenSSL for TLS, say) brings its runtime package along.
RUN ldd /opt/pedonav/bin/pedonav | awk '$2 == "=>" && $3 ~ /^\// { print $3 }' \
  | while read -r library; do \
      dpkg -S "${library}" 2>/dev/null || dpkg -S "$(readlink -f "${library}")" \
        || { echo "no Debian package owns ${library}" >&2; exit 1; }; \
    done \
  | cut -d: -f1 | sort -u > /runtime-packages \
 && echo "runtime packages: $(tr '\n' ' ' < /runtime-packages)"

# Runtime stage: those libraries, the binary and web/, nothing to compile with.
FROM debian:bookworm-slim
COPY --from=build /runtime-packages /tmp/runtime-packages
# libssl3 also when the build did not link it: small, and what an https healthcheck or TLS needs.
RUN apt-get update \
 && xargs -a /tmp/runtime-packages \
      env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends libssl3 \
 && apt-get clean && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages
RUN groupadd --system --gid 10001 pedonav \
 && useradd --system --uid 10001 --gid pedonav --home-dir /data --no-create-home \
      --shell /usr/sbin/nologin pedonav \
 && mkdir -p /data && chown pedonav:pedonav /data
COPY --from=build /opt/pedonav /opt/pedonav
ENV PATH=/opt/pedonav/bin:$PATH \
    PEDONAV_HOST=0.0.0.0 \
    PEDONAV_PORT=8080 \
    PEDONAV_DB=/data/pedonav.db
VOLUME /data
WORKDIR /data
# Numeric, so that Kubernetes can verify runAsNonRoot.
USER 10001:10001
EXPOSE 8080
# The binary checks /readyz itself (storage answers); it reads PEDONAV_PORT like the server.
HEALTHCHECK --interval=15s --timeout=5s --start-period=10s --retries=3 \
  CMD ["pedonav", "healthcheck", "--timeout", "3"]
# serve finishes in-flight requests and commits their batches on SIGTERM, then exits 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["pedonav", "serve"]
