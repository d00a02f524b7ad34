#!/usr/bin/env bash
# The deployment, for real (CI runs this after `make test`; `make container-test` runs it alone):
#  1. builds deploy/Dockerfile, unchanged, with podman: no Docker engine runs here, and Docker Hub
#     is unreachable, so the debian:bookworm-slim base is made locally with debootstrap (once,
#     then cached in podman's storage);
#  2. runs the image with buildah (`podman run` fails on this kernel's cgroups) on a /data volume:
#     waits for the image's own HEALTHCHECK, uploads the simulated corridor, checks 88 steps over
#     about 66 m, checks that the server runs as non-root and stops cleanly on SIGTERM, then starts
#     a fresh container on the same volume and finds the session unchanged;
#  3. checks deploy/nginx/pedonav.conf with `nginx -t` and, with three pedonav processes behind it,
#     that every request of a session lands on the same replica;
#  and, between 1 and 2, that compose.yaml, k8s/ and nginx/ agree with the image
#  (deploy/check_manifests.py: no cluster or Docker engine here to read them).
# Usage: deploy/test-container.sh [--proxy-only]   (--proxy-only: step 3 alone, no image build)
# Needs root (apt-get for what is missing, podman's storage). Environment: PEDONAV_BINARY (the
# host binary for steps 2 and 3, default build/release/server/pedonav), JOBS (compile jobs in the
# image build, default 2), KEEP=1 keeps the temporary folder.
set -euo pipefail
cd "$(dirname "$0")/.."

proxy_only=0
case "${1:-}" in
  "") ;;
  --proxy-only) proxy_only=1 ;;
  *)
    echo "usage: $0 [--proxy-only]" >&2
    exit 2
    ;;
esac

binary=${PEDONAV_BINARY:-build/release/server/pedonav}
jobs=${JOBS:-2}
image=localhost/pedonav:ci
base_image=docker.io/library/debian:bookworm-slim
api_key=ci-container-test-key-0123456789
uid=10001 # the image's USER
started=$SECONDS

say() { printf 'test-container [%4ds] %s\n' "$((SECONDS - started))" "$*" >&2; }
fail() {
  printf 'test-container: FAIL: %s\n' "$*" >&2
  exit 1
}

[ "$(id -u)" -eq 0 ] || fail "run as root (podman's storage, apt-get for missing tools)"
[ -x "$binary" ] || fail "no pedonav binary at $binary (make build, or set PEDONAV_BINARY)"
binary=$(realpath "$binary")

work=$(mktemp -d /tmp/pedonav-container-test.XXXXXX)
chmod 0711 "$work" # nginx workers (nobody) reach their temporary folders below it
pids=()            # processes this script started, stopped on exit
containers=()      # buildah containers this script made, removed on exit

cleanup() {
  local status=$?
  for pid in "${pids[@]}"; do
    if kill -0 "$pid" 2>/dev/null; then
      kill -TERM "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -KILL "$pid" 2>/dev/null || true
    fi
    wait "$pid" 2>/dev/null || true
  done
  for container in "${containers[@]}"; do buildah rm "$container" >/dev/null 2>&1 || true; done
  if [ "$status" -ne 0 ]; then
    for log in "$work"/*.log "$work"/nginx/error.log; do
      [ -s "$log" ] || continue
      echo "--- last lines of $log" >&2
      tail -n 25 "$log" >&2
    done
  fi
  if [ "${KEEP:-0}" = 1 ]; then echo "kept $work" >&2; else rm -rf "$work"; fi
  exit "$status"
}
trap cleanup EXIT

# --- tools -------------------------------------------------------------------------------------
missing=()
for tool in podman:podman buildah:buildah debootstrap:debootstrap nginx:nginx openssl:openssl \
  curl:curl jq:jq sqlite3:sqlite3; do
  command -v "${tool%%:*}" >/dev/null || missing+=("${tool#*:}")
done
/usr/bin/python3 -c 'import yaml' 2>/dev/null || missing+=(python3-yaml) # check_manifests.py
if [ ${#missing[@]} -gt 0 ]; then
  say "installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if [ ! -f /etc/containers/containers.conf ]; then
  # This kernel refuses the default ulimits podman would set on every container.
  mkdir -p /etc/containers
  printf '[containers]\ndefault_ulimits = []\n' >/etc/containers/containers.conf
fi

# --- helpers -----------------------------------------------------------------------------------
free_port() {
  local port
  while :; do
    port=$((20000 + RANDOM % 20000))
    ss -Htln "sport = :$port" | grep -q . || { echo "$port"; return; }
  done
}
new_container() { # a fresh container from the image, named in $container
  container=$(buildah from --pull=never "$image") || fail "buildah from $image failed"
  containers+=("$container")
  # buildah run mounts an empty folder of its own at each VOLUME of the image, over a -v bind of
  # the same path; an engine replaces the volume by the bind. Drop the volume from the container.
  buildah config --volume /data- "$container"
}
in_container() { # container, command...: runs it beside the server (same options as the server)
  local container=$1
  shift
  buildah run --isolation chroot --network host -e PEDONAV_PORT="$port" "$container" -- "$@"
}
descendant_named() { # pid, name: the first descendant process with that name
  local child
  for child in $(pgrep -P "$1"); do
    if [ "$(cat "/proc/$child/comm" 2>/dev/null)" = "$2" ]; then
      echo "$child"
      return 0
    fi
    descendant_named "$child" "$2" && return 0
  done
  return 1
}
start_server() { # container, log, extra buildah run options...: the image's ENTRYPOINT, detached
  local container=$1 log=$2
  shift 2
  buildah run --isolation chroot --network host -v "$data:/data" -e PEDONAV_PORT="$port" "$@" \
    "$container" -- "${entrypoint[@]}" >"$log" 2>&1 &
  run_pid=$!
  pids+=("$run_pid")
  # Healthy when the image's HEALTHCHECK command, run inside the container, says so.
  local deadline=$((SECONDS + 60))
  until in_container "$container" "${healthcheck[@]}" >"$work/health.out" 2>&1; do
    kill -0 "$run_pid" 2>/dev/null || fail "the container's server exited before it was healthy"
    [ $SECONDS -lt $deadline ] || fail "not healthy after 60 s: $(cat "$work/health.out")"
    sleep 0.5
  done
  server_pid=$(descendant_named "$run_pid" pedonav) || fail "no pedonav process under buildah run"
  say "healthy: $(head -n1 "$work/health.out") (server pid $server_pid)"
}
stop_server() { # SIGTERM to the server, as `docker stop` does; it must exit 0 within 30 s
  kill -TERM "$server_pid"
  local deadline=$((SECONDS + 30))
  while kill -0 "$run_pid" 2>/dev/null; do
    [ $SECONDS -lt $deadline ] || fail "the server did not stop within 30 s of SIGTERM"
    sleep 0.2
  done
  local status=0
  wait "$run_pid" || status=$?
  [ "$status" -eq 0 ] || fail "the container exited with $status after SIGTERM"
  grep -q 'pedonav serve: stopped' "$1" || fail "no 'stopped' line in the server's log"
}
api() { # curl against the container's server with the API key; fails on HTTP errors
  curl -sS --fail-with-body --max-time 60 -H "Authorization: Bearer $api_key" "$@"
}
# The simulated corridor's phone and walker: the paper's calibration and the walker's 0.75 m stride
# (the default Weinberg model would estimate its synthetic bounce at about 61.6 m).
corridor_session='{"settings": {"calibration": {"preset": "saleh2012"}, "step_length_m": 0.75}}'

check_corridor() { # base URL, session id, CA file or "": 88 steps over ~66 m, straight ahead
  local base=$1 id=$2 ca=()
  if [ -n "${3:-}" ]; then ca=(--cacert "$3"); fi
  local session trajectory
  session=$(api "${ca[@]}" "$base/v1/sessions/$id") || fail "GET session $id: $session"
  trajectory=$(api "${ca[@]}" "$base/v1/sessions/$id/trajectory") ||
    fail "GET trajectory $id: $trajectory"
  jq -e '.summary.steps == 88' <<<"$session" >/dev/null ||
    fail "session $id: $(jq -c '.summary.steps' <<<"$session") steps, expected 88"
  jq -e '(.summary.distance_m - 66 | fabs) < 1.32' <<<"$session" >/dev/null ||
    fail "session $id: distance $(jq '.summary.distance_m' <<<"$session") m, expected 66 m ± 2 %"
  jq -e '(.points | length) == 88 and (.points[-1].position_m.y - 66 | fabs) < 2 and
         (.points[-1].position_m.x | fabs) < 2' <<<"$trajectory" >/dev/null ||
    fail "session $id: trajectory ends at $(jq -c '.points[-1].position_m' <<<"$trajectory") after $(jq '.points | length' <<<"$trajectory") points, expected 88 points ending near (0, 66)"
}

start_host_server() { # name, db: `pedonav serve` of the host's binary on a free loopback port
  "$binary" serve --host 127.0.0.1 --port 0 --db "$2" --api-keys "ci:$api_key" --no-access-log \
    2>"$work/$1.log" &
  pids+=($!)
  for _ in $(seq 100); do
    grep -q 'listening on' "$work/$1.log" && break
    sleep 0.1
  done
  host_port=$(grep -o 'listening on http://127.0.0.1:[0-9]*' "$work/$1.log" | cut -d: -f3)
  [ -n "$host_port" ] || fail "$1: the host's pedonav serve did not start"
}

make_base_image() { # debian:bookworm-slim from debootstrap, unless podman has it already
  if podman image exists "$base_image"; then
    say "base image $base_image: present"
  else
    say "making $base_image with debootstrap (Docker Hub is unreachable)"
    rootfs=$work/rootfs
    debootstrap --variant=minbase bookworm "$rootfs" http://deb.debian.org/debian \
      >"$work/debootstrap.log" 2>&1 || fail "debootstrap failed (log above)"
    # Package sources as in the official image: the release, its updates and security fixes.
    rm -f "$rootfs/etc/apt/sources.list"
    cat >"$rootfs/etc/apt/sources.list.d/debian.sources" <<'EOF'
Types: deb
URIs: http://deb.debian.org/debian
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: http://deb.debian.org/debian-security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
    rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
    tar -C "$rootfs" -c . | podman import --change 'CMD ["bash"]' - "$base_image" >/dev/null
    rm -rf "$rootfs"
    podman image exists "$base_image" || fail "podman import did not make $base_image"
  fi
}

build_image() { # deploy/Dockerfile, unchanged, and what the image declares
  say "building $image from deploy/Dockerfile (podman build, JOBS=$jobs)"
  build_started=$SECONDS
  # --format docker: the OCI format has no HEALTHCHECK.
  podman build --isolation chroot --network host --pull=never --format docker \
    --build-arg JOBS="$jobs" -f deploy/Dockerfile -t "$image" . >"$work/build.log" 2>&1 ||
    fail "podman build failed (log above)"
  say "built in $((SECONDS - build_started)) s; $(grep -m1 '^runtime packages: ' "$work/build.log" || echo 'runtime packages: (cached layer)')"
  say "image size: $(podman image inspect "$image" --format '{{.Size}}' | numfmt --to=iec)"
  # Each build leaves its build stage behind untagged (~700 MB); keep the last day's as a cache.
  podman image prune -f --filter until=24h >/dev/null

  # What the image declares, as Docker and Kubernetes read it.
  # (podman keeps the health check beside Config, where Docker's image config has it inside.)
  inspect=$work/image-config.json
  podman image inspect "$image" |
    jq '.[0] | .Config + {Healthcheck: (.Config.Healthcheck // .Healthcheck)}' >"$inspect"
  expect_json() { # jq filter over the image's config, expected value, what it means
    local got
    got=$(jq -c "$1" "$inspect")
    [ "$got" = "$2" ] || fail "image: $3: expected $2, found $got"
  }
  expect_json '.User' "\"$uid:$uid\"" "USER (numeric, non-root)"
  expect_json '.Entrypoint' '["pedonav","serve"]' "ENTRYPOINT"
  expect_json '[.Env[] | select(startswith("PEDONAV_"))] | sort' \
    '["PEDONAV_DB=/data/pedonav.db","PEDONAV_HOST=0.0.0.0","PEDONAV_PORT=8080"]' "PEDONAV_* defaults"
  expect_json '.Volumes | keys' '["/data"]' "VOLUME"
  expect_json '.ExposedPorts | keys' '["8080/tcp"]' "EXPOSE"
  expect_json '.StopSignal' '"SIGTERM"' "STOPSIGNAL"
  expect_json '.Healthcheck.Test[0:3]' '["CMD","pedonav","healthcheck"]' "HEALTHCHECK"
  mapfile -t entrypoint < <(jq -r '.Entrypoint[]' "$inspect")
  mapfile -t healthcheck < <(jq -r '.Healthcheck.Test[1:][]' "$inspect")
}

test_container() { # the image run on a volume: health, the corridor, non-root, stop, restart
  data=$work/data
  mkdir -p "$data" "$work/secrets"
  chown "$uid:$uid" "$data" # a bind mount keeps the host's owner: the image's user must own it
  printf '# id:key\nci:%s\n' "$api_key" >"$work/secrets/api-keys"
  chmod 0644 "$work/secrets/api-keys"
  port=$(free_port)
  base=http://127.0.0.1:$port

  say "no API keys: the server must refuse to listen on 0.0.0.0"
  new_container
  refusing=$container
  status=0
  buildah run --isolation chroot --network host -v "$data:/data" -e PEDONAV_PORT="$port" \
    "$refusing" -- "${entrypoint[@]}" >"$work/refusal.log" 2>&1 || status=$?
  if [ "$status" -ne 2 ] || ! grep -q 'refusing to listen on 0.0.0.0' "$work/refusal.log"; then
    fail "without API keys the server exited with $status: $(cat "$work/refusal.log")"
  fi

  say "first container: keys from a file (PEDONAV_API_KEYS_FILE), /data on $data, port $port"
  new_container
  first=$container
  start_server "$first" "$work/container1.log" -v "$work/secrets:/run/secrets:ro" \
    -e PEDONAV_API_KEYS_FILE=/run/secrets/api-keys
  grep -q "listening on http://0.0.0.0:$port" "$work/container1.log" ||
    fail "the server does not listen on 0.0.0.0: $(head -n1 "$work/container1.log")"
  read -r real_uid effective_uid _ < <(awk '/^Uid:/ { print $2, $3, $4 }' "/proc/$server_pid/status")
  if [ "$real_uid" != "$uid" ] || [ "$effective_uid" != "$uid" ]; then
    fail "the server runs as uid $real_uid/$effective_uid, expected $uid"
  fi
  inside_uid=$(in_container "$first" id -u)
  [ "$inside_uid" = "$uid" ] || fail "id -u in the container says $inside_uid, expected $uid"
  if in_container "$first" sh -c 'command -v g++ || command -v cmake || command -v curl'; then
    fail "the runtime image holds build tools or curl"
  fi
  say "runs as uid $uid (host /proc and id -u inside); no compiler, cmake or curl in the image"

  status=$(curl -s -o /dev/null -w '%{http_code}' "$base/v1/sessions")
  [ "$status" = 401 ] || fail "GET /v1/sessions without a key answered $status, expected 401"
  api -X PUT -H 'Content-Type: application/json' -d "$(jq -c '. + {name: "corridor"}' <<<"$corridor_session")" \
    "$base/v1/sessions/corridor" >/dev/null || fail "PUT /v1/sessions/corridor failed"
  api -F accelerometer=@"$corridor/accelerometer.csv" -F gyroscope=@"$corridor/gyroscope.csv" \
    "$base/v1/sessions/corridor/recording" >/dev/null || fail "posting the corridor recording failed"
  check_corridor "$base" corridor
  api "$base/v1/sessions/corridor/trajectory" >"$work/trajectory-before.json"
  say "corridor uploaded: 88 steps, $(jq '.summary.distance_m * 100 | round / 100' <<<"$(api "$base/v1/sessions/corridor")") m"

  stop_server "$work/container1.log"
  # A session of an API key is stored as owner~id (storage/sqlite_schema.cc, version 2).
  stored=$(sqlite3 "$data/pedonav.db" \
    "SELECT count(*) FROM sessions WHERE id = owner || '~corridor'") ||
    fail "no database on the volume ($data/pedonav.db)"
  [ "$stored" = 1 ] || fail "the database on the volume does not hold the session"
  say "stopped cleanly on SIGTERM (exit 0); the database is on the volume"

  say "second, fresh container on the same volume: keys from the environment (PEDONAV_API_KEYS)"
  new_container
  second=$container
  start_server "$second" "$work/container2.log" -e PEDONAV_API_KEYS="ci:$api_key"
  check_corridor "$base" corridor
  api "$base/v1/sessions/corridor/trajectory" >"$work/trajectory-after.json"
  cmp -s "$work/trajectory-before.json" "$work/trajectory-after.json" ||
    fail "the trajectory after the restart differs from the one before"
  say "the session survived the restart unchanged"

  # The backup deploy/README.md describes: SQLite's online backup of the live database, then the
  # copy served by another pedonav.
  sqlite3 "$data/pedonav.db" ".backup '$work/backup.db'" || fail "sqlite3 .backup of the live database"
  integrity=$(sqlite3 "$work/backup.db" 'PRAGMA integrity_check')
  [ "$integrity" = ok ] || fail "the backup's integrity check says: $integrity"
  start_host_server backup "$work/backup.db"
  check_corridor "http://127.0.0.1:$host_port" corridor
  say "online backup of the running container's database: intact, serves the session"

  stop_server "$work/container2.log"
  say "stopped cleanly again"
}

test_proxy() { # deploy/nginx/pedonav.conf in front of three replicas
  tls=$work/tls
  mkdir -p "$tls"
  openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=localhost \
    -addext subjectAltName=DNS:localhost,IP:127.0.0.1 \
    -keyout "$tls/pedonav.key" -out "$tls/pedonav.crt" 2>"$work/openssl.out" ||
    fail "openssl could not make a certificate"

  replica_ports=()
  for i in 0 1 2; do
    start_host_server "replica$i" "$work/replica$i.db"
    replica_ports+=("$host_port")
  done
  say "replicas on ports ${replica_ports[*]}"

  # The repository's configuration with the replicas' names, the certificate's folder and the
  # listening ports replaced; each replacement must have happened.
  nginx_dir=$work/nginx
  mkdir -p "$nginx_dir"/tmp/{client_body,proxy,fastcgi,uwsgi,scgi}
  chown -R nobody:nogroup "$nginx_dir/tmp"
  https_port=$(free_port)
  http_port=$(free_port)
  sed -e "s|pedonav-0\.pedonav:8080|127.0.0.1:${replica_ports[0]}|" \
    -e "s|pedonav-1\.pedonav:8080|127.0.0.1:${replica_ports[1]}|" \
    -e "s|pedonav-2\.pedonav:8080|127.0.0.1:${replica_ports[2]}|" \
    -e "s|/etc/nginx/tls/|$tls/|" \
    -e "s|listen 443 ssl|listen 127.0.0.1:$https_port ssl|" \
    -e "s|listen 80;|listen 127.0.0.1:$http_port;|" \
    deploy/nginx/pedonav.conf >"$nginx_dir/pedonav.conf"
  for expected in "server 127.0.0.1:${replica_ports[0]} " "server 127.0.0.1:${replica_ports[1]} " \
    "server 127.0.0.1:${replica_ports[2]} " "ssl_certificate     $tls/pedonav.crt" \
    "ssl_certificate_key $tls/pedonav.key" "listen 127.0.0.1:$https_port ssl" \
    "listen 127.0.0.1:$http_port;" "hash \$pedonav_session consistent;"; do
    grep -qF "$expected" "$nginx_dir/pedonav.conf" ||
      fail "deploy/nginx/pedonav.conf changed shape: no '$expected' after the test's substitutions"
  done
  ! grep -v '^ *#' "$nginx_dir/pedonav.conf" | grep -Eq 'pedonav-[0-9]+\.pedonav|/etc/nginx|listen +(80|443)' ||
    fail "deploy/nginx/pedonav.conf has upstreams, paths or ports the test does not replace"
  cat >"$nginx_dir/nginx.conf" <<EOF
daemon off;
user nobody nogroup;
worker_processes 1;
pid $nginx_dir/nginx.pid;
error_log $nginx_dir/error.log warn;
events { worker_connections 256; }
http {
  access_log $nginx_dir/access.log;
  client_body_temp_path $nginx_dir/tmp/client_body;
  proxy_temp_path $nginx_dir/tmp/proxy;
  fastcgi_temp_path $nginx_dir/tmp/fastcgi;
  uwsgi_temp_path $nginx_dir/tmp/uwsgi;
  scgi_temp_path $nginx_dir/tmp/scgi;
  include $nginx_dir/pedonav.conf;
}
EOF
  nginx_args=(-p "$nginx_dir/" -e "$nginx_dir/error.log" -c "$nginx_dir/nginx.conf")
  nginx -t "${nginx_args[@]}" >"$work/nginx-t.log" 2>&1 || fail "nginx -t: $(cat "$work/nginx-t.log")"
  say "nginx -t: $(grep -o 'syntax is ok' "$work/nginx-t.log"), $(grep -o 'test is successful' "$work/nginx-t.log")"
  nginx "${nginx_args[@]}" &
  pids+=($!)
  proxy=https://127.0.0.1:$https_port
  for _ in $(seq 50); do
    curl -s -o /dev/null --cacert "$tls/pedonav.crt" "$proxy/livez" && break
    sleep 0.1
  done
  api --cacert "$tls/pedonav.crt" "$proxy/readyz" >/dev/null || fail "no /readyz through nginx"
  status=$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$http_port/v1/sessions")
  [ "$status" = 301 ] || fail "plain HTTP answered $status, expected a 301 to https"

  # One-second batches of the corridor, in the API's JSON ([t_ns, x, y, z] in order).
  batches=$work/batches
  mkdir -p "$batches"
  awk -F, -v out="$batches" '
    FNR == 1 { sensor = (FILENAME ~ /gyroscope/) ? "gyroscope" : "accelerometer"; next }
    {
      second = int($1)
      if (second > last) last = second
      sample = sprintf("[%.0f,%s,%s,%s]", $1 * 1e9, $2, $3, $4)
      rows[sensor, second] = rows[sensor, second] (rows[sensor, second] == "" ? "" : ",") sample
    }
    END {
      for (s = 0; s <= last; s++) {
        file = sprintf("%s/%03d.json", out, s)
        printf "{\"seq\":%d,\"accelerometer\":[%s],\"gyroscope\":[%s]}\n", s,
               rows["accelerometer", s], rows["gyroscope", s] > file
        close(file)
      }
    }' "$corridor/accelerometer.csv" "$corridor/gyroscope.csv"
  batch_count=$(find "$batches" -name '*.json' | wc -l)

  sessions=16
  say "through nginx: $sessions sessions by PUT, half with the recording, half with $batch_count batches each"
  via_proxy=(--cacert "$tls/pedonav.crt")
  for n in $(seq "$sessions"); do
    id=walk-$n
    status=$(api "${via_proxy[@]}" -o /dev/null -w '%{http_code}' -X PUT \
      -H 'Content-Type: application/json' -d "$corridor_session" "$proxy/v1/sessions/$id") ||
      fail "PUT $id through nginx failed"
    [ "$status" = 201 ] || fail "PUT $id answered $status, expected 201"
    # A retried create is safe, and routed to the same replica: it finds the session.
    status=$(api "${via_proxy[@]}" -o /dev/null -w '%{http_code}' -X PUT \
      -H 'Content-Type: application/json' -d "$corridor_session" "$proxy/v1/sessions/$id") ||
      fail "repeated PUT $id through nginx failed"
    [ "$status" = 200 ] || fail "repeated PUT $id answered $status, expected 200"
    if [ $((n % 2)) -eq 1 ]; then
      api "${via_proxy[@]}" -F accelerometer=@"$corridor/accelerometer.csv" \
        -F gyroscope=@"$corridor/gyroscope.csv" "$proxy/v1/sessions/$id/recording" >/dev/null ||
        fail "recording upload to $id through nginx failed"
    else
      for batch in "$batches"/*.json; do
        api "${via_proxy[@]}" -H 'Content-Type: application/json' --data-binary @"$batch" \
          "$proxy/v1/sessions/$id/batches" >/dev/null ||
          fail "batch $(basename "$batch") of $id through nginx failed"
      done
      api "${via_proxy[@]}" -X POST -H 'Content-Length: 0' "$proxy/v1/sessions/$id/end" >/dev/null ||
        fail "ending $id through nginx failed"
    fi
    check_corridor "$proxy" "$id" "$tls/pedonav.crt"
  done

  # Each session on exactly one replica, with all its batches there; more than one replica used.
  declare -A owned=()
  for n in $(seq "$sessions"); do
    id=walk-$n
    holders=()
    for i in 0 1 2; do
      status=$(curl -s -o "$work/direct.json" -w '%{http_code}' -H "Authorization: Bearer $api_key" \
        "http://127.0.0.1:${replica_ports[$i]}/v1/sessions/$id")
      case $status in
        200) holders+=("$i") ;;
        404) ;;
        *) fail "replica $i answered $status for $id" ;;
      esac
      if [ "$status" = 200 ] && [ $((n % 2)) -eq 0 ]; then
        jq -e --argjson n "$batch_count" '.batches == $n and .summary.steps == 88' "$work/direct.json" \
          >/dev/null || fail "$id on replica $i: $(jq -c '{batches, steps: .summary.steps}' "$work/direct.json"), expected $batch_count batches and 88 steps"
      fi
    done
    [ ${#holders[@]} -eq 1 ] || fail "$id is held by replicas [${holders[*]}], expected exactly one"
    owned[${holders[0]}]=$((${owned[${holders[0]}]:-0} + 1))
  done
  for i in 0 1 2; do
    listed=$(api "http://127.0.0.1:${replica_ports[$i]}/v1/sessions?limit=500" | jq '.sessions | length')
    [ "$listed" -eq "${owned[$i]:-0}" ] ||
      fail "replica $i lists $listed sessions, but holds ${owned[$i]:-0} of ours"
  done
  [ ${#owned[@]} -ge 2 ] || fail "all $sessions sessions hashed to one replica: routing is not spreading"
  say "every session on exactly one replica (sessions per replica: 0=${owned[0]:-0} 1=${owned[1]:-0} 2=${owned[2]:-0})"
}

# --- main ----------------------------------------------------------------------------------------
corridor=$work/corridor
"$binary" simulate --scenario corridor --out "$corridor" >/dev/null
if [ "$proxy_only" = 0 ]; then
  make_base_image
  build_image
  /usr/bin/python3 deploy/check_manifests.py deploy "$inspect" || fail "deploy/ disagrees (above)"
  say "compose.yaml, k8s/ and nginx/ agree with each other and with the image"
  test_container
else
  /usr/bin/python3 deploy/check_manifests.py deploy || fail "deploy/ disagrees (above)"
fi
test_proxy
say "PASS in $((SECONDS - started)) s"
