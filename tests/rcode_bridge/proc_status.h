// What /proc says about a process a test started (aibo-sim, rcode-bridge,
// aibo-dash): its resident memory and its open descriptors, for tests that a
// peer cannot grow a process's memory or exhaust its descriptors; and a way to
// lower its descriptor limit. Linux only.
#ifndef AIBO_TESTS_RCODE_BRIDGE_PROC_STATUS_H_
#define AIBO_TESTS_RCODE_BRIDGE_PROC_STATUS_H_

#include <sys/resource.h>
#include <sys/types.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <system_error>

namespace aibo::testing {

// Whether a process's resident memory measures our code. Under AddressSanitizer
// freed blocks wait in a quarantine (up to 256 MB) before they are unmapped,
// and every block carries redzones and shadow; ThreadSanitizer adds shadow too.
// There the tests skip their memory bounds, which the normal build checks,
// and check everything else.
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define AIBO_TESTS_SANITIZED_ALLOCATOR 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define AIBO_TESTS_SANITIZED_ALLOCATOR 1
#endif
#ifdef AIBO_TESTS_SANITIZED_ALLOCATOR
inline constexpr bool kRssMeasuresOurCode = false;
#else
inline constexpr bool kRssMeasuresOurCode = true;
#endif

// VmRSS of pid in KiB, from /proc/PID/status; -1 when it cannot be read.
inline long VmRssKib(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (status >> key) {
    if (key == "VmRSS:") {
      long kib = -1;
      status >> kib;
      return kib;
    }
    status.ignore(1 << 16, '\n');
  }
  return -1;
}

// The descriptors pid has open, by number; empty when /proc/PID/fd cannot be
// read.
inline std::set<int> OpenFdNumbers(pid_t pid) {
  std::set<int> fds;
  std::error_code ec;
  std::filesystem::directory_iterator it("/proc/" + std::to_string(pid) + "/fd", ec);
  for (; !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    fds.insert(std::stoi(it->path().filename().string()));
  }
  return fds;
}

// Sets pid's descriptor limit (soft; the hard one stays), saying whether it
// could: a test's way to run a process out of descriptors.
inline bool LimitDescriptors(pid_t pid, rlim_t soft) {
  rlimit old{};
  if (prlimit(pid, RLIMIT_NOFILE, nullptr, &old) != 0) return false;
  const rlimit lowered{soft, old.rlim_max};
  return prlimit(pid, RLIMIT_NOFILE, &lowered, nullptr) == 0;
}

// How many descriptors pid has open; 0 when /proc/PID/fd cannot be read.
inline int OpenFds(pid_t pid) { return static_cast<int>(OpenFdNumbers(pid).size()); }

// The number the kernel gives pid's next descriptor (the lowest free one): a
// descriptor limit of this leaves pid none to open.
inline int LowestFreeFd(pid_t pid) {
  const std::set<int> fds = OpenFdNumbers(pid);
  int n = 0;
  while (fds.contains(n)) ++n;
  return n;
}

}  // namespace aibo::testing

#endif  // AIBO_TESTS_RCODE_BRIDGE_PROC_STATUS_H_
