# Shell functions for the libFuzzer targets (fuzz/README.md), sourced by
# deploy/fuzz.sh (CI's 30 s regression) and bench/fuzz.sh (longer runs).
# Callers set -euo pipefail and cd to the repository root.

FUZZ_BUILD=build-fuzz
FUZZ_TARGETS=(rcode_reader rcode_reply sim_interpreter daemon_config scenario
              record_payload jsonl_import dash_http)

# build_fuzzers: configures and builds every target in build-fuzz/ with clang
# (-fsanitize=fuzzer,address,undefined), leaving the other trees alone.
build_fuzzers() {
  local jobs
  jobs=$(nproc 2>/dev/null || echo 2)
  # -O1 with line tables only: stacks name file and line, and the build takes
  # far less time than RelWithDebInfo's full debug info.
  cmake -S . -B "$FUZZ_BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
    -DCMAKE_CXX_COMPILER=clang++ -DAIBO_BUILD_FUZZERS=ON \
    -DAIBO_BUILD_TESTS=OFF -DAIBO_BUILD_BENCH=OFF >/dev/null
  nice cmake --build "$FUZZ_BUILD" -j"$jobs" --target aibo-fuzzers
}

# run_fuzzer NAME SECONDS: runs NAME_fuzzer for SECONDS over a copy of
# fuzz/corpus/NAME (the committed seeds stay as they are), then prints one line:
#   NAME seconds=S execs=N cov=C ft=F corpus=U
# execs is libFuzzer's stat::number_of_executed_units, cov and ft its final
# coverage and feature counts. A crash, leak, timeout (10 s per input) or
# out-of-memory (2 GB) fails the run: the input is kept under
# $FUZZ_ARTIFACTS (default build-fuzz/artifacts/) and the log tail printed.
run_fuzzer() {
  local name=$1 seconds=$2
  local bin="$FUZZ_BUILD/fuzz/${name}_fuzzer" seeds="fuzz/corpus/$name"
  local artifacts=${FUZZ_ARTIFACTS:-$FUZZ_BUILD/artifacts}/$name
  local work log rc=0
  work=$(mktemp -d)
  log="$work/log"
  mkdir -p "$work/corpus" "$artifacts"
  artifacts=$(cd "$artifacts" && pwd)
  bin=$(realpath "$bin")
  cp -r "$seeds/." "$work/corpus/"
  # The fuzzers write nothing outside the temporary directory they are run in.
  (cd "$work" && TMPDIR="$work" nice "$bin" -max_total_time="$seconds" \
    -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$artifacts/" corpus) >"$log" 2>&1 || rc=$?
  local last execs cov ft units
  last=$(grep -E '^#[0-9]+' "$log" | tail -n 1 || true)
  cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$last")
  ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$last")
  execs=$(sed -nE 's/^stat::number_of_executed_units: *([0-9]+)/\1/p' "$log")
  units=$(find "$work/corpus" -type f | wc -l)
  echo "$name seconds=$seconds execs=${execs:-?} cov=${cov:-?} ft=${ft:-?} corpus=$units"
  if [ "$rc" -ne 0 ]; then
    echo "$name: FAILED (exit $rc); inputs kept in $artifacts/" >&2
    tail -n 40 "$log" >&2
  fi
  rm -rf "$work"
  return "$rc"
}

# run_fuzzers SECONDS [PARALLEL]: run_fuzzer for every target, at most
# PARALLEL (default 1) at a time; fails when any run failed.
run_fuzzers() {
  local seconds=$1 parallel=${2:-1} failed=0 name
  for name in "${FUZZ_TARGETS[@]}"; do
    while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || failed=1; done
    run_fuzzer "$name" "$seconds" &
  done
  while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n || failed=1; done
  return "$failed"
}
