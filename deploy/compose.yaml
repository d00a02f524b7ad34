# One pedonav container with its database on a named volume.
#   echo "app:$(openssl rand -hex 24)" > deploy/api-keys    # id:key lines, 16+ character keys
#   docker compose -f deploy/compose.yaml up -d --build     # or: podman-compose
# The API is then on http://localhost:8080 (put TLS in front: deploy/nginx/pedonav.conf).
name: pedonav

services:
  pedonav:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: pedonav:latest
    restart: unless-stopped
    ports:
      - "8080:8080"
    environment:
      PEDONAV_API_KEYS_FILE: /run/secrets/pedonav-api-keys
      # PEDONAV_API_KEYS: "app:..."  # instead of the file, comma-separated id:key entries
    secrets:
      - pedonav-api-keys
    volumes:
      - pedonav-data:/data
    # The image's HEALTHCHECK, spelled out: the binary asks its own /readyz (no curl in the image).
    healthcheck:
      test: ["CMD", "pedonav", "healthcheck", "--timeout", "3"]
      interval: 15s
      timeout: 5s
      start_period: 10s
      retries: 3
    # SIGTERM lets in-flight batches commit; a long upload may need more than Docker's 10 s.
    stop_signal: SIGTERM
    stop_grace_period: 30s
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]

volumes:
  pedonav-data:

secrets:
  pedonav-api-keys:
    file: ./api-keys
