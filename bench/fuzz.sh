#!/usr/bin/env bash
# bench/fuzz.sh N [PARALLEL]: builds the libFuzzer targets and runs each for N
# minutes (PARALLEL at a time, default 1), printing per target the executions
# (stat::number_of_executed_units), libFuzzer's final cov: and ft: and the
# corpus size reached, then the machine's load. Results: docs/FUZZING.md.
set -euo pipefail
cd "$(dirname "$0")/.."
source deploy/fuzz-lib.sh
minutes=${1:?usage: bench/fuzz.sh MINUTES [PARALLEL]}
build_fuzzers >/dev/null
echo "# bench/fuzz.sh $minutes ${2:-1}: $(date -u +%FT%TZ), $(nproc) cores"
status=0
run_fuzzers $((minutes * 60)) "${2:-1}" || status=$?
echo "# load after: $(uptime | sed 's/.*load average/load average/')"
exit "$status"
