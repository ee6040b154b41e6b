#!/usr/bin/env bash
# The whole test suite on a fresh Debian 12 machine: installs what is needed,
# builds every target once, runs every test through ctest, builds every
# program again with clang's thread-safety analysis as an error, builds the
# libFuzzer targets and runs each for 30 s over its corpus (deploy/fuzz.sh),
# then teaches the recommended profile's rows on 3 seeds each through the
# whole stack (experiments/run-all --quick: about 7 minutes on 2 cores; it
# checks that the runs complete, not their figures, and writes nothing to
# experiments/results), then builds everything again with AddressSanitizer
# and UndefinedBehaviorSanitizer in its own tree and runs the suite there
# (deploy/sanitizers.sh asan), and last runs the threaded tests that do not
# run gRPC under ThreadSanitizer in a third tree (deploy/sanitizers.sh tsan).
# docs/TESTING.md says what each stage costs, and why the tests that run gRPC
# are not in the ThreadSanitizer stage.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh
cd build
ctest --output-on-failure --timeout 900 -j"$(nproc 2>/dev/null || echo 2)"
cd ..
bash deploy/thread-safety.sh
bash deploy/fuzz.sh
experiments/run-all --quick --jobs "$(nproc 2>/dev/null || echo 2)"
bash deploy/sanitizers.sh asan
bash deploy/sanitizers.sh tsan
