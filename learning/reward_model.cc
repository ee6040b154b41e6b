#include "learning/reward_model.h"

#include <algorithm>
#include <cmath>

#include "learning/detail/hash.h"

namespace aibo::learning {
namespace {

using detail::Mix64;

bool SameKey(const TransitionKey& a, const TransitionKey& b, bool transition) {
  if (a.state != b.state) return false;
  if (!transition) return true;
  return a.has_previous == b.has_previous &&
         (!a.has_previous || (a.previous == b.previous && a.action == b.action));
}

uint64_t TransitionHash(const TransitionKey& t, bool transition) {
  uint64_t h = Mix64(t.state);
  if (transition) {
    h = Mix64(h ^ (t.has_previous ? Mix64(t.previous + 0x9E37) : 0x51ED));
    h = Mix64(h ^ static_cast<uint64_t>(t.action + 1));
  }
  return h;
}

// The entry of a hashed multimap whose stored key is t, or nullptr.
template <typename Map>
auto FindKeyed(Map& map, uint64_t hash, const TransitionKey& t, bool transition)
    -> decltype(&map.begin()->second) {
  auto [begin, end] = map.equal_range(hash);
  for (auto it = begin; it != end; ++it) {
    if (SameKey(it->second.key, t, transition)) return &it->second;
  }
  return nullptr;
}

// How many judgements the verdict leads by.
int64_t Lead(uint32_t positive, uint32_t negative, RewardKind verdict) {
  return verdict == RewardKind::kPositiveFinal ? int64_t{positive} - negative
                                               : int64_t{negative} - positive;
}

}  // namespace

std::string_view RewardKindName(RewardKind kind) {
  switch (kind) {
    case RewardKind::kNone:
      return "none";
    case RewardKind::kRemoteControl:
      return "remote_control";
    case RewardKind::kPositiveFinal:
      return "positive_final";
    case RewardKind::kNegativeFinal:
      return "negative_final";
  }
  return "none";
}

uint64_t RewardModel::FinalHash(const TransitionKey& t) const {
  return TransitionHash(t, options_.final_key == FinalKey::kTransition);
}

uint64_t RewardModel::RcHash(const TransitionKey& t) const {
  return TransitionHash(t, options_.rc_key == FinalKey::kTransition);
}

TransitionKey RewardModel::RcKey(const TransitionKey& t) const {
  if (options_.rc_key == FinalKey::kTransition) return t;
  return TransitionKey{false, 0, -1, t.state};
}

const RewardModel::RcCounts* RewardModel::FindRc(const TransitionKey& t) const {
  return FindKeyed(rc_, RcHash(t), t, options_.rc_key == FinalKey::kTransition);
}

RewardKind RewardModel::Verdict(const FinalCounts& c) const {
  if (options_.resolve_by_evidence || options_.final_value == FinalValue::kMean) {
    RewardKind verdict = RewardKind::kNone;
    if (c.positive > c.negative) {
      verdict = RewardKind::kPositiveFinal;
    } else if (c.negative > 0) {
      verdict = RewardKind::kNegativeFinal;
    }
    // Episodes that went on past the key to the other verdict outvote it.
    if (options_.count_passages &&
        ((verdict == RewardKind::kPositiveFinal && c.positive <= c.passed_to_scolding) ||
         (verdict == RewardKind::kNegativeFinal && c.negative <= c.passed_to_praise))) {
      return RewardKind::kNone;
    }
    return verdict;
  }
  // The thesis: negative final states are checked first and take precedence.
  if (c.negative > 0) return RewardKind::kNegativeFinal;
  if (c.positive > 0) return RewardKind::kPositiveFinal;
  return RewardKind::kNone;
}

double RewardModel::Value(const FinalCounts& c, RewardKind verdict) const {
  if (options_.final_value == FinalValue::kMean) {
    return (c.positive * options_.positive_reward +
            c.negative * options_.negative_reward) /
           (c.positive + c.negative + options_.final_prior);
  }
  const double full = verdict == RewardKind::kPositiveFinal ? options_.positive_reward
                                                            : options_.negative_reward;
  if (!options_.weigh_by_consistency) return full;
  return full * ConsistencyWeight(consistency_, Lead(c.positive, c.negative, verdict));
}

bool RewardModel::Ends(const FinalCounts& c, RewardKind verdict) const {
  if (lead_to_end_ <= 0) return true;
  return Lead(c.positive, c.negative, verdict) >= lead_to_end_;
}

double RewardModel::ConsistencyWeight(double consistency, int64_t lead) {
  if (lead <= 0) return 0.0;
  // (C^d - (1-C)^d) / (C^d + (1-C)^d) = tanh(d/2 * ln(C / (1-C))).
  return std::tanh(0.5 * static_cast<double>(lead) *
                   std::log(consistency / (1.0 - consistency)));
}

double RewardModel::Consistency() const {
  const double wrong = (1.0 + static_cast<double>(disagreements_)) /
                       (10.0 + static_cast<double>(judgements_));
  return std::clamp(1.0 - wrong, 0.6, 0.99);
}

void RewardModel::CountConsistency(const FinalCounts& c, int sign) {
  const uint64_t n = uint64_t{c.positive} + c.negative;
  if (n < 2) return;
  const uint64_t minority = std::min(c.positive, c.negative);
  if (sign > 0) {
    judgements_ += n;
    disagreements_ += minority;
  } else {
    judgements_ -= n;
    disagreements_ -= minority;
  }
}

void RewardModel::Reweigh() {
  consistency_ = Consistency();
  lead_to_end_ = std::max(options_.confirm_finals, 0);
  if (!options_.weigh_by_consistency) return;
  // The smallest lead d with P = C^d / (C^d + (1-C)^d) >= 0.95, i.e.
  // d >= ln(19) / ln(C / (1-C)).
  const double d = std::log(19.0) / std::log(consistency_ / (1.0 - consistency_));
  lead_to_end_ = std::max(lead_to_end_, static_cast<int>(std::ceil(d - 1e-9)));
}

Reward RewardModel::FinalReward(const FinalCounts& c, RewardKind verdict) const {
  return {Value(c, verdict), verdict, Ends(c, verdict)};
}

Reward RewardModel::SingleJudgement(bool positive) const {
  FinalCounts c{0, {}, positive ? 1u : 0u, positive ? 0u : 1u};
  return FinalReward(c,
                     positive ? RewardKind::kPositiveFinal : RewardKind::kNegativeFinal);
}

Reward RewardModel::Lookup(const TransitionKey& t) const {
  const bool transition = options_.final_key == FinalKey::kTransition;
  auto [begin, end] = finals_.equal_range(FinalHash(t));
  for (auto it = begin; it != end; ++it) {
    if (!SameKey(it->second.key, t, transition)) continue;
    const RewardKind verdict = Verdict(it->second);
    if (verdict != RewardKind::kNone) return FinalReward(it->second, verdict);
  }
  if (FindRc(t) != nullptr)
    return {options_.remote_control_reward, RewardKind::kRemoteControl};
  return {};
}

uint64_t RewardModel::RecordRemoteControl(const TransitionKey& t) {
  const TransitionKey key = RcKey(t);
  RcCounts* c =
      FindKeyed(rc_, RcHash(key), key, options_.rc_key == FinalKey::kTransition);
  if (c == nullptr) c = &rc_.emplace(RcHash(key), RcCounts{next_id_++, key, 0})->second;
  ++c->count;
  return c->id;
}

uint64_t RewardModel::FinalKeyHash(const TransitionKey& t) const {
  if (options_.final_key == FinalKey::kTransition) return FinalHash(t);
  return FinalHash(TransitionKey{false, 0, -1, t.state});
}

uint64_t RewardModel::RecordFinal(const TransitionKey& t, bool positive) {
  const bool transition = options_.final_key == FinalKey::kTransition;
  TransitionKey key = t;
  if (!transition) key = TransitionKey{false, 0, -1, t.state};
  const uint64_t h = FinalHash(key);
  auto [begin, end] = finals_.equal_range(h);
  FinalCounts* counts = nullptr;
  for (auto it = begin; it != end; ++it) {
    if (SameKey(it->second.key, key, transition)) counts = &it->second;
  }
  if (counts == nullptr) {
    counts = &finals_.emplace(h, FinalCounts{next_id_++, key})->second;
  }
  CountConsistency(*counts, -1);
  (positive ? counts->positive : counts->negative)++;
  CountConsistency(*counts, +1);
  Reweigh();
  return counts->id;
}

void RewardModel::RecordPassages(std::span<const uint64_t> hashes, uint64_t judged,
                                 bool praised) {
  if (!options_.count_passages || finals_.empty()) return;
  // Most keys on a path have no final entry: look them up first, and count
  // each of the few that have one once.
  std::vector<uint64_t> once;
  for (uint64_t h : hashes) {
    if (h != judged && finals_.count(h) != 0 &&
        std::find(once.begin(), once.end(), h) == once.end()) {
      once.push_back(h);
    }
  }
  for (uint64_t h : once) {
    auto [begin, end] = finals_.equal_range(h);
    for (auto it = begin; it != end; ++it) {
      ++(praised ? it->second.passed_to_praise : it->second.passed_to_scolding);
    }
  }
}

Status RewardModel::Remove(uint64_t id) {
  for (auto it = rc_.begin(); it != rc_.end(); ++it) {
    if (it->second.id == id) {
      rc_.erase(it);
      return Status::Ok();
    }
  }
  for (auto it = finals_.begin(); it != finals_.end(); ++it) {
    if (it->second.id == id) {
      CountConsistency(it->second, -1);
      finals_.erase(it);
      Reweigh();
      return Status::Ok();
    }
  }
  return NotFoundError("no reward entry has id " + std::to_string(id));
}

bool RewardModel::Teaches(StateKey state) const {
  if (options_.rc_key != FinalKey::kTransition) return false;
  return std::any_of(rc_.begin(), rc_.end(), [&](const auto& e) {
    return e.second.key.has_previous && e.second.key.previous == state;
  });
}

bool RewardModel::Rewards(StateKey state) const {
  if (options_.rc_key == FinalKey::kState) {
    if (FindRc(TransitionKey{false, 0, -1, state}) != nullptr) return true;
  } else {
    for (const auto& [h, c] : rc_) {
      if (c.key.state == state) return true;
    }
  }
  for (const auto& [h, c] : finals_) {
    if (c.key.state == state) return true;
  }
  return false;
}

StatusOr<RewardEntry> RewardModel::Entry(uint64_t id) const {
  for (const auto& [h, c] : rc_) {
    if (c.id == id) return ToEntry(c);
  }
  for (const auto& [h, c] : finals_) {
    if (c.id == id) return ToEntry(c);
  }
  return NotFoundError("no reward entry has id " + std::to_string(id));
}

RewardEntry RewardModel::ToEntry(const RcCounts& c) const {
  RewardEntry e;
  e.id = c.id;
  e.kind = RewardKind::kRemoteControl;
  e.keyed_on_transition = options_.rc_key == FinalKey::kTransition;
  e.key = c.key;
  e.remote_control = c.count;
  e.reward = options_.remote_control_reward;
  return e;
}

RewardEntry RewardModel::ToEntry(const FinalCounts& c) const {
  RewardEntry e;
  e.id = c.id;
  e.kind = Verdict(c);
  e.keyed_on_transition = options_.final_key == FinalKey::kTransition;
  e.key = c.key;
  e.positive = c.positive;
  e.negative = c.negative;
  e.passed_to_praise = c.passed_to_praise;
  e.passed_to_scolding = c.passed_to_scolding;
  if (e.kind != RewardKind::kNone) {
    e.reward = Value(c, e.kind);
    e.ends = Ends(c, e.kind);
  }
  return e;
}

std::vector<RewardEntry> RewardModel::List() const {
  std::vector<RewardEntry> out;
  out.reserve(size());
  for (const auto& [h, c] : rc_) out.push_back(ToEntry(c));
  for (const auto& [h, c] : finals_) out.push_back(ToEntry(c));
  std::sort(out.begin(), out.end(),
            [](const RewardEntry& a, const RewardEntry& b) { return a.id < b.id; });
  return out;
}

std::vector<RewardEntry> RewardModel::EntriesFor(StateKey state) const {
  // Explain calls this per question: touch only the entries of this state.
  std::vector<RewardEntry> out;
  if (options_.rc_key == FinalKey::kState) {
    if (const RcCounts* c = FindRc(TransitionKey{false, 0, -1, state})) {
      out.push_back(ToEntry(*c));
    }
  } else {
    for (const auto& [h, c] : rc_) {
      if (c.key.state == state || (c.key.has_previous && c.key.previous == state)) {
        out.push_back(ToEntry(c));
      }
    }
  }
  for (const auto& [h, c] : finals_) {
    if (c.key.state == state || (c.key.has_previous && c.key.previous == state)) {
      out.push_back(ToEntry(c));
    }
  }
  std::sort(out.begin(), out.end(),
            [](const RewardEntry& a, const RewardEntry& b) { return a.id < b.id; });
  return out;
}

size_t RewardModel::num_positive() const {
  size_t n = 0;
  for (const auto& [h, c] : finals_) n += Verdict(c) == RewardKind::kPositiveFinal;
  return n;
}

size_t RewardModel::num_negative() const {
  size_t n = 0;
  for (const auto& [h, c] : finals_) n += Verdict(c) == RewardKind::kNegativeFinal;
  return n;
}

void RewardModel::Save(detail::ByteWriter* out) const {
  out->Put<uint64_t>(next_id_);
  out->Put<uint64_t>(rc_.size());
  for (const RewardEntry& e : List()) {
    if (e.kind != RewardKind::kRemoteControl) continue;
    out->Put<uint64_t>(e.id);
    out->Put<uint64_t>(e.key.state);
    out->Put<uint32_t>(e.remote_control);
    if (options_.rc_key == FinalKey::kTransition) {
      // Models keyed on the state keep the thesis's layout.
      out->Put<uint8_t>(e.key.has_previous);
      out->Put<uint64_t>(e.key.previous);
      out->Put<int32_t>(e.key.action);
    }
  }
  out->Put<uint64_t>(finals_.size());
  for (const RewardEntry& e : List()) {
    if (e.kind == RewardKind::kRemoteControl) continue;
    out->Put<uint64_t>(e.id);
    out->Put<uint8_t>(e.key.has_previous);
    out->Put<uint64_t>(e.key.previous);
    out->Put<int32_t>(e.key.action);
    out->Put<uint64_t>(e.key.state);
    out->Put<uint32_t>(e.positive);
    out->Put<uint32_t>(e.negative);
    if (options_.count_passages) {
      // Models without passages keep the layout they had before them.
      out->Put<uint32_t>(e.passed_to_praise);
      out->Put<uint32_t>(e.passed_to_scolding);
    }
  }
}

Status RewardModel::Load(detail::ByteReader* in) {
  Clear();
  Status s = LoadEntries(in);
  if (!s.ok()) {
    Clear();
    return s;
  }
  for (const auto& [h, c] : finals_) CountConsistency(c, +1);
  Reweigh();
  return s;
}

Status RewardModel::LoadEntries(detail::ByteReader* in) {
  auto truncated = [](const char* what, uint64_t i, uint64_t n) {
    return DataLossError("reward model is truncated in " + std::string(what) + " " +
                         std::to_string(i) + " of " + std::to_string(n));
  };
  auto bad = [](const char* what, uint64_t i, const std::string& why) {
    return DataLossError("reward model " + std::string(what) + " " + std::to_string(i) +
                         " " + why);
  };
  uint64_t n = 0;
  if (!in->Get(&next_id_) || !in->Get(&n)) {
    return DataLossError("reward model is truncated in its header");
  }
  // Each entry takes more than a byte, so a count past the bytes left is damage.
  if (n > in->remaining()) {
    return DataLossError("reward model counts " + std::to_string(n) +
                         " remote-control entries in " + std::to_string(in->remaining()) +
                         " bytes");
  }
  for (uint64_t i = 0; i < n; ++i) {
    RcCounts c;
    if (!in->Get(&c.id) || !in->Get(&c.key.state) || !in->Get(&c.count)) {
      return truncated("remote-control entry", i, n);
    }
    if (options_.rc_key == FinalKey::kTransition) {
      uint8_t has_previous = 0;
      int32_t action = 0;
      if (!in->Get(&has_previous) || !in->Get(&c.key.previous) || !in->Get(&action)) {
        return truncated("remote-control entry", i, n);
      }
      if (has_previous > 1 || action < -1) {
        return bad("remote-control entry", i, "has a malformed transition key");
      }
      c.key.has_previous = has_previous != 0;
      c.key.action = action;
    }
    rc_.emplace(RcHash(c.key), c);
  }
  if (!in->Get(&n)) return DataLossError("reward model is truncated before its finals");
  if (n > in->remaining()) {
    return DataLossError("reward model counts " + std::to_string(n) +
                         " final entries in " + std::to_string(in->remaining()) +
                         " bytes");
  }
  for (uint64_t i = 0; i < n; ++i) {
    FinalCounts c;
    uint8_t has_previous = 0;
    int32_t action = 0;
    if (!in->Get(&c.id) || !in->Get(&has_previous) || !in->Get(&c.key.previous) ||
        !in->Get(&action) || !in->Get(&c.key.state) || !in->Get(&c.positive) ||
        !in->Get(&c.negative)) {
      return truncated("final entry", i, n);
    }
    if (options_.count_passages &&
        (!in->Get(&c.passed_to_praise) || !in->Get(&c.passed_to_scolding))) {
      return truncated("final entry", i, n);
    }
    if (has_previous > 1 || action < -1) {
      return bad("final entry", i, "has a malformed transition key");
    }
    c.key.has_previous = has_previous != 0;
    c.key.action = action;
    finals_.emplace(FinalHash(c.key), c);
  }
  return Status::Ok();
}

uint64_t RewardModel::Fingerprint() const {
  uint64_t sum = Mix64(next_id_);
  const bool transition = options_.rc_key == FinalKey::kTransition;
  for (const auto& [h, c] : rc_) {
    sum += Mix64(Mix64((transition ? h : c.key.state) ^ c.id) + c.count);
  }
  for (const auto& [h, c] : finals_) {
    sum +=
        Mix64(Mix64(h ^ c.id) + (static_cast<uint64_t>(c.positive) << 32) + c.negative);
    if (c.passed_to_praise != 0 || c.passed_to_scolding != 0) {
      sum += Mix64(Mix64(c.id) + (static_cast<uint64_t>(c.passed_to_praise) << 32) +
                   c.passed_to_scolding);
    }
  }
  return sum;
}

void RewardModel::Clear() {
  rc_.clear();
  finals_.clear();
  next_id_ = 1;
  judgements_ = disagreements_ = 0;
  Reweigh();
}

}  // namespace aibo::learning
