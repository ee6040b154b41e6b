// DashModel: what the dashboard knows right now, as JSON text. Each piece
// ("status", "policy", "yard", ...) is the latest value of its kind; a few
// (rewards, faults) keep their most recent entries. Every update is also
// published to the FanOut as {"type": KIND, "data": JSON}, so an open page
// sees it at once; Snapshot() is what a page that just connected starts from.
//
// The model stores JSON text it is given without parsing it: callers hand it
// well-formed JSON (the aibod link renders protobuf messages).
//
// Thread-safe: updates come from the aibod link's threads, Snapshot() from the
// HTTP server's.
#ifndef AIBO_CLIENTS_DASH_DASH_MODEL_H_
#define AIBO_CLIENTS_DASH_DASH_MODEL_H_

#include <cstddef>
#include <deque>
#include <map>
#include <string>
#include <string_view>

#include "clients/dash/fan_out.h"
#include "common/mutex.h"

namespace aibo::dash {

struct DashModelOptions {
  FanOut* fan_out = nullptr;  // not owned; may be null (nothing published)
  size_t recent_limit = 50;   // entries kept per list
};

class DashModel {
 public:
  explicit DashModel(DashModelOptions options);

  // Replaces the latest value of `kind` and publishes it.
  void Set(std::string_view kind, std::string json);
  // Appends to the list `kind` (oldest dropped past recent_limit) and
  // publishes the new entry alone.
  void Append(std::string_view kind, std::string json);
  // Publishes without storing (e.g. every event as it arrives).
  void Publish(std::string_view kind, const std::string& json);

  // {"KIND": latest, ..., "LIST": [entries], ...} over everything stored.
  std::string Snapshot() const;
  // The latest value of `kind`, or "null".
  std::string Get(std::string_view kind) const;

  // {"type": kind, "data": json}
  static std::string Envelope(std::string_view kind, const std::string& json);

 private:
  const DashModelOptions options_;
  mutable Mutex mu_;
  std::map<std::string, std::string, std::less<>> latest_ GUARDED_BY(mu_);
  std::map<std::string, std::deque<std::string>, std::less<>> lists_ GUARDED_BY(mu_);
};

// `text` as a JSON string literal, quotes included.
std::string JsonQuote(std::string_view text);

}  // namespace aibo::dash

#endif  // AIBO_CLIENTS_DASH_DASH_MODEL_H_
