#!/usr/bin/env bash
# The fuzzers' regression stage of CI: builds every libFuzzer target in
# build-fuzz/ and runs each for 30 s over its committed corpus (fuzz/corpus/),
# failing on any crash, leak, timeout or broken property. FUZZ_SECONDS
# changes the time per target.
set -euo pipefail
cd "$(dirname "$0")/.."
source deploy/fuzz-lib.sh
build_fuzzers
run_fuzzers "${FUZZ_SECONDS:-30}"
echo "fuzz.sh: ${#FUZZ_TARGETS[@]} targets clean"
