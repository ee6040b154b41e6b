#!/usr/bin/env bash
# The thread-safety check CI runs: builds the daemon, the store, the bridge,
# the simulator and every client with clang's -Wthread-safety as an error
# (common/thread_annotations.h), in build-tsa/. First it proves the check can
# fail: a member written without its mutex must not compile.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
flags="-Wthread-safety -Werror=thread-safety"

probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
cat >"$probe/unguarded.cc" <<'CC'
#include "common/mutex.h"
struct Counter {
  aibo::Mutex mu;
  int n GUARDED_BY(mu) = 0;
  void Bump() { ++n; }  // no lock: the analysis must refuse this
};
int main() { Counter c; c.Bump(); }
CC
if clang++ -std=c++20 -fsyntax-only $flags -I. "$probe/unguarded.cc" 2>/dev/null; then
  echo "thread-safety.sh: clang accepted an unguarded write; the check cannot fail" >&2
  exit 1
fi

cmake -S . -B build-tsa -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS="$flags" -DAIBO_BUILD_TESTS=OFF -DAIBO_BUILD_BENCH=OFF >/dev/null
cmake --build build-tsa -j"$jobs" --target \
  aibod rcode-bridge aibo-sim aiboctl aibo-joy aibo-dash aibo-teacher
echo "thread-safety.sh: clean"
