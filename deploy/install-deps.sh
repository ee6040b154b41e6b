#!/usr/bin/env bash
# Installs every Debian 12 package aibo-learn needs to build, test and run.
# Idempotent: packages already present are left as they are. Run as root.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config git clang
  # clang's sanitizer runtimes and llvm-symbolizer, for deploy/sanitizers.sh
  libclang-rt-14-dev llvm
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc
  libboost-dev libboost-system-dev
  libsqlite3-dev sqlite3
  libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libtomlplusplus-dev
  libsdl2-dev libsystemd-dev
  python3 python3-grpcio python3-protobuf
  chromium nodejs npm librsvg2-bin
  openssl
  # a Debian 12 root to install the package into, and systemd to boot it
  # (tests/deploy/package_root_test.sh)
  mmdebstrap systemd-container iproute2
)

if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then exec sudo "$0" "$@"; fi
  echo "install-deps.sh: must run as root (or with sudo available)" >&2
  exit 1
fi

# Node.js from another source (e.g. nodesource, which bundles npm) satisfies the
# browser tests; Debian's npm would conflict with it.
if command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1; then
  kept=()
  for p in "${packages[@]}"; do
    [ "$p" = nodejs ] || [ "$p" = npm ] || kept+=("$p")
  done
  packages=("${kept[@]}")
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps.sh: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps.sh: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y --no-install-recommends "${missing[@]}"
