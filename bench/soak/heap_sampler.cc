// heap_sampler: a preload library that tells aibod's heap memory from the rest
// of its resident memory, for taking the soak's memory growth apart:
//
//   HEAP_SAMPLER_S=10 LD_PRELOAD=$PWD/build/bench/libheap_sampler.so nice
//   ./build/bench/soak --minutes 4 --idle-s 20 --keep    (one command line)
//
// Every HEAP_SAMPLER_S seconds, in a process whose executable's name contains
// "aibod" (the soak's other processes inherit the preload and ignore it), it
// writes one line to stderr (the kept aibod.err): malloc's heap (mallinfo2:
// taken from the system, in use, free and kept), SQLite's memory
// (sqlite3_memory_used, when linked) and the process's RssAnon. Its thread
// does not allocate, so it makes no malloc arena of its own.
#include <dlfcn.h>
#include <fcntl.h>
#include <malloc.h>
#include <pthread.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace {

long RssAnonKb() {
  char buf[4096];
  const int fd = open("/proc/self/status", O_RDONLY);
  if (fd < 0) return -1;
  const ssize_t n = read(fd, buf, sizeof buf - 1);
  close(fd);
  if (n <= 0) return -1;
  buf[n] = 0;
  const char* at = std::strstr(buf, "RssAnon:");
  return at == nullptr ? -1 : std::atol(at + 8);
}

void* Sample(void* arg) {
  const unsigned period = static_cast<unsigned>(reinterpret_cast<long>(arg));
  using MemoryUsed = long long (*)();
  const auto sqlite_used =
      reinterpret_cast<MemoryUsed>(dlsym(RTLD_DEFAULT, "sqlite3_memory_used"));
  timespec start{};
  clock_gettime(CLOCK_MONOTONIC, &start);
  for (;;) {
    sleep(period);
    const struct mallinfo2 m = mallinfo2();
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    char line[256];
    const int len = std::snprintf(
        line, sizeof line,
        "heap_sampler %ld s: heap %zu kB (in use %zu, free %zu), mmapped %zu kB, "
        "sqlite %lld kB, RssAnon %ld kB\n",
        static_cast<long>(now.tv_sec - start.tv_sec), m.arena / 1024, m.uordblks / 1024,
        m.fordblks / 1024, m.hblkhd / 1024, sqlite_used ? sqlite_used() / 1024 : -1LL,
        RssAnonKb());
    if (len > 0) (void)!write(2, line, static_cast<size_t>(len));
  }
  return nullptr;
}

__attribute__((constructor)) void Start() {
  const char* period = std::getenv("HEAP_SAMPLER_S");
  if (period == nullptr || std::atol(period) <= 0) return;
  char exe[256];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) return;
  exe[n] = 0;
  if (std::strstr(exe, "aibod") == nullptr) return;
  pthread_t thread;
  if (pthread_create(&thread, nullptr, Sample,
                     reinterpret_cast<void*>(std::atol(period))) == 0) {
    pthread_detach(thread);
  }
}

}  // namespace
