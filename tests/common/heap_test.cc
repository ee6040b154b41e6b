#include "common/heap.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <latch>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace aibo {
namespace {

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define AIBO_OWN_ALLOCATOR 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define AIBO_OWN_ALLOCATOR 1
#endif

// This process's anonymous resident memory, in kB (/proc/self/status).
long RssAnonKb() {
  std::ifstream in("/proc/self/status");
  std::string key;
  long kb = -1;
  while (in >> key) {
    if (key == "RssAnon:") {
      in >> kb;
      break;
    }
  }
  return kb;
}

TEST(CommonHeapTest, ReleasingTheFreeHeapGivesBackPagesThatAreNotAtItsTop) {
#if defined(AIBO_OWN_ALLOCATOR) || !defined(__GLIBC__)
  GTEST_SKIP() << "needs glibc's allocator";
#else
  constexpr size_t kBlock = 4000;    // far below malloc's mmap threshold
  constexpr size_t kBlocks = 16384;  // about 64 MB
  std::vector<std::unique_ptr<char[]> > blocks;
  blocks.reserve(kBlocks);
  for (size_t i = 0; i < kBlocks; ++i) {
    blocks.push_back(std::make_unique<char[]>(kBlock));
    blocks.back()[0] = static_cast<char>(i);  // resident
  }
  // Held above them, so that free() cannot simply shrink the heap's top.
  auto pin = std::make_unique<char[]>(kBlock);
  pin[0] = 1;
  blocks.clear();
  const long freed = RssAnonKb();
  ReleaseFreeHeap();
  const long released = RssAnonKb();
  ASSERT_GT(freed, 0);
  // glibc keeps the freed 64 MB resident until asked; at least half must go.
  EXPECT_LT(released, freed - 32 * 1024)
      << "RssAnon " << freed << " kB -> " << released << " kB";
  EXPECT_EQ(pin[0], 1);
#endif
}

#if defined(__GLIBC__) && !defined(AIBO_OWN_ALLOCATOR)
// How many arenas malloc has made (malloc_info's <heap> elements).
int HeapArenas() {
  char* text = nullptr;
  size_t size = 0;
  FILE* out = open_memstream(&text, &size);
  malloc_info(0, out);
  std::fclose(out);
  int arenas = 0;
  for (const char* at = text; (at = std::strstr(at, "<heap nr=")) != nullptr; ++at)
    ++arenas;
  std::free(text);
  return arenas;
}
#endif

TEST(CommonHeapTest, ThreadsShareTheBoundedArenas) {
#if defined(AIBO_OWN_ALLOCATOR) || !defined(__GLIBC__)
  GTEST_SKIP() << "needs glibc's allocator";
#else
  if (std::getenv("MALLOC_ARENA_MAX") != nullptr)
    GTEST_SKIP() << "MALLOC_ARENA_MAX is set";
  // A fresh process, since arenas made before the bound stay.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        BoundHeapArenas(2);
        // Eight threads that allocate while all are alive: glibc would give
        // each an arena of its own.
        constexpr int kThreads = 8;
        std::latch all_allocated(kThreads);
        std::vector<std::thread> threads;
        for (int i = 0; i < kThreads; ++i) {
          threads.emplace_back([&all_allocated] {
            auto p = std::make_unique<char[]>(1000);
            p[0] = 1;
            all_allocated.arrive_and_wait();
          });
        }
        for (std::thread& t : threads) t.join();
        const int arenas = HeapArenas();
        std::fprintf(stderr, "%d arenas\n", arenas);
        std::exit(arenas <= 2 ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
#endif
}

}  // namespace
}  // namespace aibo
