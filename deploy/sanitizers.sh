#!/usr/bin/env bash
# The sanitizer stages CI runs after the normal suite, each in its own tree:
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer (with LeakSanitizer) in
#         build-asan/, and the whole ctest suite under it;
#   tsan  ThreadSanitizer in build-tsan/, and the tests of the binaries whose
#         code under test runs threads of its own, except those that run
#         gRPC (below: Debian's gRPC is not instrumented).
# Every program is built sanitized, so the aibod, rcode-bridge, aibo-sim and
# aibo-dash processes the tests start are checked too. Their reports go to
# files in a fresh directory (log_path) rather than to a stderr that a test may
# read or discard, and the stage fails if any file appears there, printing it.
# Suppressions (deploy/sanitizers/*.supp) name only frames inside Debian's
# uninstrumented libraries, never ours.
# Usage: deploy/sanitizers.sh asan|tsan [extra ctest arguments, e.g. -R Store]
set -euo pipefail
cd "$(dirname "$0")/.."
kind=${1:-}
[ $# -gt 0 ] && shift
jobs=$(nproc 2>/dev/null || echo 2)
supp=$PWD/deploy/sanitizers

case "$kind" in
  asan)
    sanitize="-fsanitize=address,undefined -fno-sanitize-recover=undefined"
    targets=()
    select=()
    excluded=
    ;;
  tsan)
    sanitize="-fsanitize=thread"
    # The binaries whose code under test runs threads of its own: the
    # primitives the daemon's threads share (common: Inbox, Mutex,
    # ChildProcess, GuardedAcceptor), the store's writer thread, aibod's
    # brain strand, event hub and stream limits, the bridge's reader thread
    # and aibo-sim's server thread, and the learning core's pool (a dream's
    # parallel-for must touch disjoint ranges). The clients' are left out.
    binaries=(common_test storage_test server_test rcode_bridge_test learning_test)
    targets=(--target "${binaries[@]}")
    # Left out: the tests that run gRPC, in the test or in a process it
    # starts (integration_test is all of that kind). Debian's gRPC,
    # protobuf and abseil are not instrumented, so TSan sees none of the
    # locks and atomics that order their hand-overs to our threads and
    # reports every such object; docs/TESTING.md has the count. They need
    # those libraries built with -fsanitize=thread.
    with_grpc='ServerServicesTest|ExportStreamTest|SimWorldService|BridgeSimTest'
    with_grpc+='|BridgeDryRunTest|RcodeBridgeProcessTest|RcodeBridgeConfigTest|OverGrpc'
    select=(-L "^($(IFS='|'; echo "${binaries[*]}"))\$")
    excluded="|$with_grpc"
    ;;
  *)
    echo "usage: deploy/sanitizers.sh asan|tsan [ctest arguments...]" >&2
    exit 2
    ;;
esac
tree=build-$kind

# clang, as build-tsa/ (thread-safety.sh): one compiler for every analysis
# tree. RelWithDebInfo's flags are replaced, not added to: -O1 keeps the
# slowdown near 2x (TSan 5-10x), line tables are enough for the reports'
# file:line, and without -DNDEBUG every assert() is checked too.
cmake -S . -B "$tree" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -fno-omit-frame-pointer $sanitize" \
  -DCMAKE_EXE_LINKER_FLAGS="$sanitize" -DCMAKE_SHARED_LINKER_FLAGS="$sanitize" \
  -DAIBO_BUILD_BENCH=OFF >/dev/null
cmake --build "$tree" -j"$jobs" "${targets[@]}"

reports=$(mktemp -d "${TMPDIR:-/tmp}/aibo-$kind-reports.XXXXXX")
# One log_path for every tool: UBSan shares ASan's runtime and its common flags.
log="log_path=$reports/report"
# allocator_may_return_null: a failed allocation returns null, as glibc's
# nothrow new does, so the code that reports one is what is tested
# (QTableTest.AnAllocationThatFailsIsReportedNotThrown asks for petabytes);
# ASan's and TSan's default reports and aborts instead.
export ASAN_OPTIONS="$log:detect_leaks=1:check_initialization_order=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="$log:print_stacktrace=1"
# A used suppression is not a report: its summary is not printed.
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export TSAN_OPTIONS="$log:suppressions=$supp/tsan.supp:print_suppressions=0:second_deadlock_stack=1:allocator_may_return_null=1"

# First prove the stage can fail: a program built with the same flags that
# does what this sanitizer must catch has to leave a report file behind.
probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
case "$kind" in
  asan) bad='int main(int argc, char**) { int* p = new int[4]; p[argc + 3] = 1; delete[] p; }' ;;
  tsan) bad='#include <thread>
int n;
int main() { std::thread t([] { ++n; }); ++n; t.join(); }' ;;
esac
echo "$bad" >"$probe/bad.cc"
clang++ -std=c++20 -O1 -g $sanitize "$probe/bad.cc" -o "$probe/bad"
if "$probe/bad" 2>/dev/null || [ -z "$(find "$reports" -type f)" ]; then
  echo "sanitizers.sh $kind: the probe left no report in $reports; the stage cannot fail" >&2
  exit 1
fi
rm -f "$reports"/*

# The tests that run a process out of descriptors on purpose (their names say
# OutOfDescriptors) are left to the normal suite: the sanitizer's runtime
# needs descriptors of its own in the process it checks. UBSan's vptr check
# probes the vtable through a pipe, so every check its cache has not seen
# reports "invalid vptr, memory cannot be printed" for an object whose vptr it
# has just read; a report cannot open its log file; LeakSanitizer cannot read
# /proc/self/task at exit. Their reports would be the runtime's, not ours.
starved=OutOfDescriptors
# PackageDeb and PackageDebInstallRoot (the pattern matches both) build and
# test the .deb in a gcc tree of their own: nothing of it is sanitized, so
# they would only add a build to the stage.
failed=0
(cd "$tree" && ctest --output-on-failure --timeout 900 -j"$jobs" "${select[@]}" \
  -E "$starved|PackageDeb$excluded" "$@") || failed=1
# A file that holds nothing but allocator_may_return_null's warnings (a
# refused allocation that our code was handed null for, as intended above)
# is printed but is no report; any other line makes it one.
failed_allocation='^(==[0-9]+==)?WARNING: AddressSanitizer failed to allocate 0x[0-9a-f]+ bytes$'
found=()
while IFS= read -r f; do
  if ! grep -qvE "$failed_allocation|^$" "$f"; then
    echo "sanitizers.sh $kind: a refused allocation, handed back as null: $(cat "$f")"
    continue
  fi
  found+=("$f")
  echo "==== sanitizers.sh $kind: report $f"
  cat "$f"
done < <(find "$reports" -type f | sort)
if [ ${#found[@]} -gt 0 ]; then
  echo "sanitizers.sh $kind: ${#found[@]} sanitizer report(s), kept in $reports" >&2
  exit 1
fi
rm -rf "$reports"
if [ "$failed" -ne 0 ]; then
  echo "sanitizers.sh $kind: tests failed" >&2
  exit 1
fi
echo "sanitizers.sh $kind: clean"
