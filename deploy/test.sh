#!/usr/bin/env bash
# The whole test suite on a fresh Debian 12 machine: installs what is needed,
# builds every target once, runs every test through ctest, then builds every
# program again with clang's thread-safety analysis as an error.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh
cd build
ctest --output-on-failure --timeout 900 -j"$(nproc 2>/dev/null || echo 2)"
cd ..
bash deploy/thread-safety.sh
