#include "storage/record_payload.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <vector>

#include "common/quote.h"

namespace aibo::storage {
namespace {

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// key -> value, refusing duplicates and malformed pairs.
StatusOr<std::map<std::string, std::string, std::less<>>> Pairs(std::string_view text,
                                                                std::string_view what) {
  std::map<std::string, std::string, std::less<>> out;
  size_t i = 0;
  while (i < text.size()) {
    if (text[i] == ' ') {
      ++i;
      continue;
    }
    size_t end = text.find(' ', i);
    if (end == std::string_view::npos) end = text.size();
    std::string_view pair = text.substr(i, end - i);
    const size_t eq = pair.find('=');
    if (eq == std::string_view::npos || eq == 0) {
      return InvalidArgumentError(std::string(what) + ": '" + QuoteForError(pair) +
                                  "' is not key=value");
    }
    std::string key(pair.substr(0, eq));
    if (!out.emplace(key, std::string(pair.substr(eq + 1))).second) {
      return InvalidArgumentError(std::string(what) + ": " + key + " given twice");
    }
    i = end;
  }
  return out;
}

class Reader {
 public:
  Reader(std::map<std::string, std::string, std::less<>> pairs, std::string what)
      : pairs_(std::move(pairs)), what_(std::move(what)) {}

  Status Double(std::string_view key, double* out) {
    AIBO_ASSIGN_OR_RETURN(std::string v, Take(key));
    return ParseDouble(key, v, out);
  }
  Status Int(std::string_view key, int* out) {
    double d = 0;
    AIBO_RETURN_IF_ERROR(Double(key, &d));
    // Range first: converting a double outside int's range is undefined.
    constexpr double kMin = std::numeric_limits<int>::min();
    constexpr double kMax = std::numeric_limits<int>::max();
    if (!(d >= kMin && d <= kMax) || d != std::trunc(d))
      return Bad(key, "an integer in -2147483648..2147483647");
    *out = static_cast<int>(d);
    return Status::Ok();
  }
  Status Int64(std::string_view key, int64_t* out) {
    AIBO_ASSIGN_OR_RETURN(std::string v, Take(key));
    errno = 0;
    char* end = nullptr;
    const long long n = std::strtoll(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || errno != 0) return Bad(key, "an integer");
    *out = n;
    return Status::Ok();
  }
  Status Bool(std::string_view key, bool* out) {
    double d = 0;
    AIBO_RETURN_IF_ERROR(Double(key, &d));
    if (d != 0 && d != 1) return Bad(key, "0 or 1");
    *out = d == 1;
    return Status::Ok();
  }
  // Items split at every comma. An empty item is refused: the encoders never
  // write one, and "a,,b" or "a," would not read back as it was written
  // (found by fuzz/record_payload_fuzzer.cc). No items at all is "".
  Status List(std::string_view key, std::vector<std::string>* out) {
    AIBO_ASSIGN_OR_RETURN(std::string v, Take(key));
    out->clear();
    if (v.empty()) return Status::Ok();
    size_t i = 0;
    while (true) {
      size_t end = v.find(',', i);
      if (end == std::string::npos) end = v.size();
      if (end == i) return Bad(key, "a comma-separated list without empty items");
      out->push_back(v.substr(i, end - i));
      if (end == v.size()) return Status::Ok();
      i = end + 1;
    }
  }
  Status Doubles(std::string_view key, std::vector<double>* out) {
    std::vector<std::string> items;
    AIBO_RETURN_IF_ERROR(List(key, &items));
    out->clear();
    for (const std::string& item : items) {
      double d = 0;
      AIBO_RETURN_IF_ERROR(ParseDouble(key, item, &d));
      out->push_back(d);
    }
    return Status::Ok();
  }
  // INVALID_ARGUMENT naming a key that was not read.
  Status Done() const {
    if (pairs_.empty()) return Status::Ok();
    return InvalidArgumentError(what_ + ": unknown key '" + pairs_.begin()->first + "'");
  }

 private:
  StatusOr<std::string> Take(std::string_view key) {
    auto it = pairs_.find(key);
    if (it == pairs_.end()) {
      return InvalidArgumentError(what_ + ": " + std::string(key) + " is missing");
    }
    std::string v = std::move(it->second);
    pairs_.erase(it);
    return v;
  }
  Status ParseDouble(std::string_view key, const std::string& v, double* out) const {
    errno = 0;
    char* end = nullptr;
    const double d = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || errno == ERANGE) return Bad(key, "a number");
    *out = d;
    return Status::Ok();
  }
  Status Bad(std::string_view key, const char* expected) const {
    return InvalidArgumentError(what_ + ": " + std::string(key) + " is not " + expected);
  }

  std::map<std::string, std::string, std::less<>> pairs_;
  std::string what_;
};

}  // namespace

std::string EncodeLiveParams(const learning::LiveParams& p) {
  return "alpha=" + Num(p.alpha) + " gamma=" + Num(p.gamma) + " lambda=" + Num(p.lambda) +
         " beta=" + Num(p.beta) + " epsilon=" + Num(p.epsilon) +
         " r_rc=" + Num(p.remote_control_reward);
}

StatusOr<learning::LiveParams> DecodeLiveParams(std::string_view text) {
  AIBO_ASSIGN_OR_RETURN(auto pairs, Pairs(text, "set_params payload"));
  Reader r(std::move(pairs), "set_params payload");
  learning::LiveParams p;
  AIBO_RETURN_IF_ERROR(r.Double("alpha", &p.alpha));
  AIBO_RETURN_IF_ERROR(r.Double("gamma", &p.gamma));
  AIBO_RETURN_IF_ERROR(r.Double("lambda", &p.lambda));
  AIBO_RETURN_IF_ERROR(r.Double("beta", &p.beta));
  AIBO_RETURN_IF_ERROR(r.Double("epsilon", &p.epsilon));
  AIBO_RETURN_IF_ERROR(r.Double("r_rc", &p.remote_control_reward));
  AIBO_RETURN_IF_ERROR(r.Done());
  return p;
}

std::string EncodeDreamOptions(const learning::DreamOptions& o) {
  std::string widths;
  for (double w : o.rbf_width) widths += (widths.empty() ? "" : ",") + Num(w);
  std::string outcomes;
  for (learning::Outcome oc : o.filter.outcomes)
    outcomes += (outcomes.empty() ? "" : ",") + std::string(learning::OutcomeName(oc));
  std::string modes;
  for (const std::string& m : o.filter.modes) modes += (modes.empty() ? "" : ",") + m;
  return "max_passes=" + std::to_string(o.max_passes) + " tolerance=" + Num(o.tolerance) +
         " rbf=" + (o.rbf ? "1" : "0") + " rbf_width=" + widths +
         " fading_memory=" + (o.fading_memory ? "1" : "0") +
         " fading_decay=" + Num(o.fading_decay) +
         " fading_slots=" + std::to_string(o.fading_slots) +
         " model_replay=" + (o.model_replay ? "1" : "0") +
         " planning_updates=" + std::to_string(o.planning_updates) +
         " since_us=" + std::to_string(o.filter.since_micros) + " outcomes=" + outcomes +
         " modes=" + modes;
}

StatusOr<learning::DreamOptions> DecodeDreamOptions(std::string_view text) {
  AIBO_ASSIGN_OR_RETURN(auto pairs, Pairs(text, "dream payload"));
  Reader r(std::move(pairs), "dream payload");
  learning::DreamOptions o;
  AIBO_RETURN_IF_ERROR(r.Int("max_passes", &o.max_passes));
  AIBO_RETURN_IF_ERROR(r.Double("tolerance", &o.tolerance));
  AIBO_RETURN_IF_ERROR(r.Bool("rbf", &o.rbf));
  AIBO_RETURN_IF_ERROR(r.Doubles("rbf_width", &o.rbf_width));
  AIBO_RETURN_IF_ERROR(r.Bool("fading_memory", &o.fading_memory));
  AIBO_RETURN_IF_ERROR(r.Double("fading_decay", &o.fading_decay));
  AIBO_RETURN_IF_ERROR(r.Int("fading_slots", &o.fading_slots));
  AIBO_RETURN_IF_ERROR(r.Bool("model_replay", &o.model_replay));
  AIBO_RETURN_IF_ERROR(r.Int("planning_updates", &o.planning_updates));
  AIBO_RETURN_IF_ERROR(r.Int64("since_us", &o.filter.since_micros));
  std::vector<std::string> items;
  AIBO_RETURN_IF_ERROR(r.List("outcomes", &items));
  for (const std::string& name : items) {
    bool known = false;
    for (int k = 0; k < 4 && !known; ++k) {
      const auto oc = static_cast<learning::Outcome>(k);
      if (learning::OutcomeName(oc) == name) {
        o.filter.outcomes.push_back(oc);
        known = true;
      }
    }
    if (!known) {
      return InvalidArgumentError("dream payload: outcomes: unknown outcome '" + name +
                                  "'");
    }
  }
  AIBO_RETURN_IF_ERROR(r.List("modes", &o.filter.modes));
  AIBO_RETURN_IF_ERROR(r.Done());
  return o;
}

}  // namespace aibo::storage
