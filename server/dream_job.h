// DreamJob: one dream running on its own thread (the offline mode's work).
//
// It loads the stored episodes (DreamSource), counts what the filter selects,
// then runs learning::Dream over inputs copied from the live learner, so the
// brain keeps serving while it runs. Callbacks arrive on the job's thread:
// `progress` after loading and after every pass, `done` exactly once with the
// result (CANCELLED after Cancel()). The caller posts them where it needs them.
// Before `done`, the job frees its inputs and the loaded episodes and returns
// the heap's free memory to the kernel (common/heap.h), on its own thread.
// Destroying the job cancels it and waits for the thread.
// Thread-safety: Cancel() may be called from any thread.
#ifndef AIBO_SERVER_DREAM_JOB_H_
#define AIBO_SERVER_DREAM_JOB_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <thread>

#include "common/status.h"
#include "learning/dreamer.h"
#include "server/learner_driver.h"

namespace aibo::server {

struct DreamJobProgress {
  bool loaded = false;       // false: still reading the store
  uint64_t episodes = 0;     // selected by the filter
  uint64_t transitions = 0;  // theirs
  learning::DreamProgress pass;
};

class DreamJob {
 public:
  using ProgressFn = std::function<void(const DreamJobProgress&)>;
  using DoneFn = std::function<void(StatusOr<learning::DreamResult>)>;

  // options.progress and options.cancel are the job's own (set here).
  DreamJob(std::unique_ptr<learning::DreamInputs> inputs, DreamSource source,
           learning::DreamOptions options, ProgressFn progress, DoneFn done);
  ~DreamJob();
  DreamJob(const DreamJob&) = delete;
  DreamJob& operator=(const DreamJob&) = delete;

  void Cancel() { cancel_.store(true); }

 private:
  void Run();

  std::unique_ptr<learning::DreamInputs> inputs_;
  DreamSource source_;
  learning::DreamOptions options_;
  ProgressFn progress_;
  DoneFn done_;
  std::atomic<bool> cancel_{false};
  std::thread thread_;
};

}  // namespace aibo::server

#endif  // AIBO_SERVER_DREAM_JOB_H_
