#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: installs what is needed, builds,
# and runs aibo-learn. Arguments are passed to the program.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh --target aibo-demo
exec ./build/experiments/aibo-demo "$@"
