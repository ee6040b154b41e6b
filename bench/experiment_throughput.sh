#!/usr/bin/env bash
# Experiment throughput through the real stack (aibo-teacher driving aibod,
# rcode-bridge and aibo-sim at world.speed "max"): episodes per second with
# --jobs 1 and --jobs 2, and what a 500-episode experiment takes at that rate.
#
# Usage: bench/experiment_throughput.sh [SCENARIO] [SEEDS]
#   SCENARIO  a file name in experiments/ without .toml
#             (default behaviour_sequence_recommended)
#   SEEDS     seeds per run (default 4)
# AIBO_BIN names a directory holding aibod, aibo-sim, rcode-bridge and
# aibo-teacher, to measure other binaries (an older build, say); by default
# the ones in build/.
set -euo pipefail
cd "$(dirname "$0")/.."
scenario="${1:-behaviour_sequence_recommended}"
seeds="${2:-4}"
if [ -n "${AIBO_BIN:-}" ]; then
  aibod="$AIBO_BIN/aibod" sim="$AIBO_BIN/aibo-sim" bridge="$AIBO_BIN/rcode-bridge"
  teacher="$AIBO_BIN/aibo-teacher"
else
  aibod=build/server/aibod sim=build/rcode_bridge/aibo-sim
  bridge=build/rcode_bridge/rcode-bridge teacher=build/clients/teacher/aibo-teacher
fi
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
echo "experiment_throughput: $scenario, $seeds seeds at \"max\"; $(uptime | sed 's/.*load/load/')"
for jobs in 1 2; do
  start=$(date +%s.%N)
  "$teacher" run "experiments/$scenario.toml" --name "t$jobs" --seeds "$seeds" \
    --jobs "$jobs" --set 'world.speed="max"' --out "$out" --no-progress \
    --aibod "$aibod" --sim "$sim" --bridge "$bridge" \
    --actions deploy/actions-ers210.toml >"$out/t$jobs.log" 2>&1
  end=$(date +%s.%N)
  # The CSV's episodes column counts each round's teaching and evaluation.
  episodes=$(awk -F, 'NR > 1 { n += $5 } END { print n }' "$out/t$jobs.csv")
  awk -v e="$episodes" -v s="$start" -v t="$end" -v j="$jobs" 'BEGIN {
    d = t - s
    printf "jobs %d: %d episodes in %.1f s = %.1f episodes/s; 500 episodes in %.0f s\n",
           j, e, d, e / d, 500 / (e / d)
  }'
done
