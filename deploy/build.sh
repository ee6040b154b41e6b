#!/usr/bin/env bash
# Configures and builds aibo-learn in ./build (Release with debug info, Ninja,
# ccache when installed). Extra arguments are passed to `cmake --build`, e.g.
# `--target aibo-demo`. Used by run.sh and test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$jobs" "$@"
