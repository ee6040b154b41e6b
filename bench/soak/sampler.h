// Sampler: the soak's /proc readings of its processes, on a thread of its
// own; the public calls are thread-safe.
#ifndef AIBO_BENCH_SOAK_SAMPLER_H_
#define AIBO_BENCH_SOAK_SAMPLER_H_

#include <sys/types.h>

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bench/soak/soak_common.h"

namespace aibo::soak {

// VmRSS and open descriptors of the processes, from /proc every few seconds
// and at the moments the soak marks.
class Sampler {
 public:
  struct Sample {
    double t_s;
    std::string mark;  // "" for a periodic sample
    std::vector<long> rss_kib;
    std::vector<int> fds;
  };
  Sampler(std::vector<pid_t> pids, double every_s)
      : pids_(std::move(pids)),
        every_(std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(every_s))),
        t0_(Clock::now()),
        thread_([this] { Run(); }) {}
  ~Sampler() { Stop(); }

  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  // Takes a sample now, marked; returns its index.
  size_t Mark(const std::string& mark) {
    std::lock_guard<std::mutex> lock(mu_);
    samples_.push_back(Take(mark));
    return samples_.size() - 1;
  }
  std::vector<Sample> samples() {
    std::lock_guard<std::mutex> lock(mu_);
    return samples_;
  }

 private:
  Sample Take(const std::string& mark) const;
  void Run();

  const std::vector<pid_t> pids_;
  const Clock::duration every_;
  const Clock::time_point t0_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::vector<Sample> samples_;
  std::thread thread_;
};

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_SAMPLER_H_
