#include "bench/soak/sampler.h"

#include "tests/rcode_bridge/proc_status.h"

namespace aibo::soak {

Sampler::Sample Sampler::Take(const std::string& mark) const {
  Sample s{std::chrono::duration<double>(Clock::now() - t0_).count(), mark, {}, {}};
  for (pid_t p : pids_) {
    s.rss_kib.push_back(testing::VmRssKib(p));
    s.fds.push_back(testing::OpenFds(p));
  }
  return s;
}

void Sampler::Run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stopping_) {
    samples_.push_back(Take(""));
    cv_.wait_for(lock, every_, [&] { return stopping_; });
  }
}

}  // namespace aibo::soak
