// Heap tuning for a long-running daemon on glibc: a bound on malloc's arenas
// and a way to hand the free memory they keep back to the kernel.
//
// Why: glibc gives threads that allocate at the same time arenas of their own
// (up to eight per core) and keeps what is freed into each for reuse, so a
// daemon whose gRPC threads serve fifty streams grows its resident memory
// with memory it no longer uses: the soak (docs/BENCHMARKS.md) measured most
// of aibod's growth as free memory held in sixteen arenas, not as anything
// aibod holds.
//
// Where the C library is not glibc, or under a sanitizer (which brings its
// own allocator), both do nothing. Thread-safe.
#ifndef AIBO_COMMON_HEAP_H_
#define AIBO_COMMON_HEAP_H_

namespace aibo {

// Caps malloc's arenas at `arenas` (>= 1) unless MALLOC_ARENA_MAX is set in
// the environment, which then decides. Call it before any thread starts:
// arenas made earlier stay.
void BoundHeapArenas(int arenas);

// Returns the free memory of every arena to the kernel (malloc_trim), whole
// pages in the middle of a heap included. It takes each arena's lock in turn,
// so allocations on other threads may wait for it: call it off the threads
// whose latency matters, after something large was freed.
void ReleaseFreeHeap();

}  // namespace aibo

#endif  // AIBO_COMMON_HEAP_H_
