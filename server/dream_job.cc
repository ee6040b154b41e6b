#include "server/dream_job.h"

#include <utility>
#include <vector>

#include "common/heap.h"

namespace aibo::server {

DreamJob::DreamJob(std::unique_ptr<learning::DreamInputs> inputs, DreamSource source,
                   learning::DreamOptions options, ProgressFn progress, DoneFn done)
    : inputs_(std::move(inputs)),
      source_(std::move(source)),
      options_(std::move(options)),
      progress_(std::move(progress)),
      done_(std::move(done)) {
  thread_ = std::thread([this] { Run(); });
}

DreamJob::~DreamJob() {
  Cancel();
  if (thread_.joinable()) thread_.join();
}

void DreamJob::Run() {
  DreamJobProgress p;
  if (progress_) progress_(p);
  StatusOr<std::vector<learning::DreamEpisode>> episodes = source_.load();
  if (!episodes.ok()) {
    done_(episodes.status().WithContext("reading the stored episodes"));
    return;
  }
  for (const learning::DreamEpisode& e : *episodes) {
    if (!options_.filter.Matches(e)) continue;
    ++p.episodes;
    p.transitions += e.steps.size();
  }
  p.loaded = true;
  if (progress_) progress_(p);
  if (cancel_.load()) {
    done_(CancelledError("the dream was cancelled"));
    return;
  }
  options_.cancel = &cancel_;
  options_.progress = [this, p](const learning::DreamProgress& pass) mutable {
    p.pass = pass;
    if (progress_) progress_(p);
  };
  StatusOr<learning::DreamResult> result = learning::Dream(*inputs_, *episodes, options_);
  // A dream frees what it loaded and copied all at once: give that back, and
  // whatever the other threads' arenas keep free, here, off the brain's
  // strand, rather than let the resident memory grow with every dream.
  std::vector<learning::DreamEpisode>().swap(*episodes);
  inputs_.reset();
  ReleaseFreeHeap();
  done_(std::move(result));
}

}  // namespace aibo::server
