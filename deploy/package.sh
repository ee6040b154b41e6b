#!/usr/bin/env bash
# Builds the Debian package aibo-learn_<version>_amd64.deb (CPack, prefix
# /usr, the programs only: no tests or benchmarks) in a build tree of its own
# and prints the package's path. docs/LAB.md says how to install and run it.
#
# Environment: AIBO_PACKAGE_BUILD_DIR (default build-package), and
# AIBO_PACKAGE_BUILD_TYPE (default Release; the package test uses
# RelWithDebInfo, whose objects the main build has already compiled).
set -euo pipefail
cd "$(dirname "$0")/.."
dir="${AIBO_PACKAGE_BUILD_DIR:-build-package}"
type="${AIBO_PACKAGE_BUILD_TYPE:-Release}"
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE="$type" -DCMAKE_INSTALL_PREFIX=/usr \
  -DAIBO_BUILD_TESTS=OFF -DAIBO_BUILD_BENCH=OFF >/dev/null
cmake --build "$dir" -j"$jobs" >&2
rm -f "$dir"/aibo-learn_*.deb
(cd "$dir" && cpack -G DEB >&2)
deb=$(ls "$dir"/aibo-learn_*.deb)
echo "$(cd "$(dirname "$deb")" && pwd)/$(basename "$deb")"
