#!/usr/bin/env bash
# Installs the Debian bookworm packages pedonav builds and tests with, when missing.
# As root it runs apt-get; otherwise it names what is missing and fails.
set -euo pipefail

packages=(
  g++ cmake ninja-build pkg-config make clang-format
  libeigen3-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libsqlite3-dev libcpp-httplib-dev libssl-dev zlib1g-dev
  libpq-dev postgresql-15  # the PostgreSQL store; its tests run in a pg_virtualenv cluster
  chromium  # headless, for the browser tests (tests/browser)
  clang-16 libclang-rt-16-dev libfuzzer-16-dev  # the libFuzzer targets (tests/fuzz, make fuzz)
)

# Node.js runs the OpenAPI schema check and the browser tests; the machine may already have one
# outside Debian.
command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$package")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
  echo "pedonav needs these Debian packages: ${missing[*]}" >&2
  echo "install them with: sudo apt-get install ${missing[*]}" >&2
  exit 1
fi
echo "installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
