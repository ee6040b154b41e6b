// RewardModel: the reward function, learnt from the person (thesis section 3.5).
//
// Three kinds of reward states: remote-control states (reached after a person's
// command; +r_rc from then on), positive final states (praise; +1) and negative
// final states (scolding; -1). Final states end the episode. A look-up checks
// finals before remote-control states and negative before positive.
// Beyond the thesis, by configuration:
//  - final feedback can be keyed on the transition (previous state, action,
//    state) rather than the state alone, so "sat down without the ball" and "sat
//    down with the ball" are different entries (the failure of Andy's test);
//  - every entry counts its positive and negative evidence, and with
//    `resolve_by_evidence` a state recorded both ways is decided by the counts
//    (ties go to negative) instead of by negative precedence alone;
//  - remote-control rewards can be keyed on the transition too (`rc_key`);
//  - every entry has a stable id and can be listed and removed;
//  - with `skip_revisited_finals`, feedback given at a state (or transition)
//    the episode had already passed through without ending is not stored as a
//    final state: the episode itself shows that reaching it does not end the
//    behaviour (a scolding for taking too long, given wherever the robot happens
//    to be). The learner still learns the feedback as the last step's reward.
//    The learner keeps the episode's path; see TdLearner;
//  - with `final_value = kMean` a final entry is worth the mean of the feedback
//    given at it, shrunk towards 0 by `final_prior` imagined neutral
//    judgements, instead of the full reward of its verdict: feedback heard once
//    weighs less than feedback confirmed, so one mistaken praise of a wrong
//    action does not outweigh a behaviour praised many times. The verdict
//    (the entry's kind) is then decided by the counts, as with
//    `resolve_by_evidence`, which the configuration must also turn on.
// Ids are assigned in recording order, so replaying the same events rebuilds the
// same model. Not thread-safe: owned by one learner.
#ifndef AIBO_LEARNING_REWARD_MODEL_H_
#define AIBO_LEARNING_REWARD_MODEL_H_

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "common/status.h"
#include "learning/detail/bytes.h"
#include "learning/q_table.h"

namespace aibo::learning {

enum class RewardKind : uint8_t {
  kNone = 0,
  kRemoteControl = 1,
  kPositiveFinal = 2,
  kNegativeFinal = 3,
};
std::string_view RewardKindName(RewardKind kind);

enum class FinalKey : uint8_t { kState = 0, kTransition = 1 };

// What a final entry is worth: its verdict's reward (the thesis: +1 or -1), or
// (positive * r+ + negative * r-) / (positive + negative + final_prior).
enum class FinalValue : uint8_t { kVerdict = 0, kMean = 1 };

struct RewardOptions {
  double remote_control_reward = 0.2;  // r_rc; the thesis used 0.1, then 0.2
  double positive_reward = 1.0;
  double negative_reward = -1.0;
  FinalKey final_key = FinalKey::kState;
  bool resolve_by_evidence = false;
  bool skip_revisited_finals = false;
  // What a person's command rewards: reaching the state (the thesis), or the
  // transition (previous state, action, state), so an action the person did
  // not choose earns nothing by landing where a command once led.
  FinalKey rc_key = FinalKey::kState;
  FinalValue final_value = FinalValue::kVerdict;
  double final_prior = 1.0;  // neutral pseudo-judgements; only with kMean
  // How many more judgements of its verdict than against it a final entry
  // needs before reaching it ends an episode by itself (Reward::ends); 0: any
  // final entry does, as in the thesis. Below that the entry is a reward and
  // not an end: the step earns its value and the episode goes on for the
  // person to judge, so one praise or scolding - mistaken, or given in a
  // situation that shares its state with another - does not end episodes.
  int confirm_finals = 0;
  // Whether the learnt final entries judge a person's command (the thesis:
  // reaching one by a command earns its reward and ends the demonstration).
  // false: a command earns r_rc wherever it leads and ends nothing; the
  // person judges their own demonstration. Applied by the learner and the
  // dream, which know who chose each action.
  bool finals_judge_commands = true;
  // Beyond the thesis: an episode that went through a final entry's key
  // without ending there, and was then judged the other way, counts against
  // the entry (RecordPassages): a scolded step that later episodes passed on
  // their way to praise is not a failure after all. A final entry keeps its
  // verdict only while that verdict's count exceeds these passages; then it is
  // no final entry, and the step's value is learnt from what follows it. So a
  // step two situations share settles at what it earns on the whole instead
  // of at -1 from its first scolding. Needs resolve_by_evidence.
  bool count_passages = false;
  // Beyond the thesis, after Advise (Griffith et al. 2013): a final entry's
  // evidence is weighed by how consistent this person's final feedback is.
  // Each judgement is taken to be right with probability C, estimated from
  // the disagreements the entries hold: the minority judgements of every
  // entry judged at least twice, over all their judgements, with a prior of
  // one disagreement in ten judgements (C = 0.9 before any are seen):
  //   C = 1 - (1 + minority) / (10 + judgements), within [0.6, 0.99].
  // An entry whose verdict leads by d judgements is right with probability
  // P = C^d / (C^d + (1-C)^d); it is worth its verdict's reward times
  // 2P - 1 (+-0.8 for one praise at C = 0.9), and it ends episodes by itself
  // only once P >= 0.95 as well as its lead meeting confirm_finals - so a
  // person often wrong, or states that two situations share, need more
  // judgements before the robot trusts them. Needs resolve_by_evidence and
  // verdict values.
  bool weigh_by_consistency = false;
};

struct Reward {
  double value = 0.0;
  RewardKind kind = RewardKind::kNone;
  // For a final entry: whether reaching it ends the episode by itself (its
  // evidence meets RewardOptions::confirm_finals). An entry that does not is
  // learnt as a reward on a step the episode goes on from.
  bool ends = false;
  bool final() const {
    return kind == RewardKind::kPositiveFinal || kind == RewardKind::kNegativeFinal;
  }
  bool terminal() const { return final() && ends; }
};

// The transition a reward is looked up for. `has_previous` is false for the
// first state of an episode (no action led to it).
struct TransitionKey {
  bool has_previous = false;
  StateKey previous = 0;
  int action = -1;  // action column index
  StateKey state = 0;
};

struct RewardEntry {
  uint64_t id = 0;
  // kRemoteControl, or the entry's current verdict for a final entry.
  RewardKind kind = RewardKind::kNone;
  bool keyed_on_transition = false;
  TransitionKey key;            // only .state is meaningful unless keyed_on_transition
  uint32_t remote_control = 0;  // times reached by a person's command
  uint32_t positive = 0;        // praise evidence
  uint32_t negative = 0;        // scolding evidence
  // Episodes that passed the key and were then praised / scolded
  // (RewardOptions::count_passages).
  uint32_t passed_to_praise = 0;
  uint32_t passed_to_scolding = 0;
  // What the entry gives now: r_rc, or the final entry's value. (Lookup checks
  // finals first, so a final entry on the same key overrides an r_rc one.)
  double reward = 0.0;
  // A final entry whose evidence lets it end an episode by itself (Reward::ends).
  bool ends = false;
};

class RewardModel {
 public:
  explicit RewardModel(RewardOptions options = {}) : options_(options) { Reweigh(); }

  const RewardOptions& options() const { return options_; }
  // Changes r_rc and the final rewards; keying changes are refused by the
  // learner's configuration check, not here.
  void set_options(const RewardOptions& options) {
    options_ = options;
    Reweigh();
  }

  // The reward for reaching t.state by t.action from t.previous.
  Reward Lookup(const TransitionKey& t) const;

  // Records that a person's command led to t.state (from t.previous by
  // t.action when rc_key is kTransition). Returns the entry id.
  uint64_t RecordRemoteControl(const TransitionKey& t);
  // The same for a state reached with no transition behind it (or rc_key kState).
  uint64_t RecordRemoteControl(StateKey state) {
    return RecordRemoteControl(TransitionKey{false, 0, -1, state});
  }
  // Records praise (positive) or scolding (negative) of t. Returns the entry id.
  uint64_t RecordFinal(const TransitionKey& t, bool positive);
  // With count_passages: an episode went through the final keys `hashes`
  // (FinalKeyHash values, each counted once) before it was praised or scolded
  // at `judged`, which does not count as passed. Entries filed under one of
  // them count the passage; two keys sharing a 64-bit hash would both count it.
  void RecordPassages(std::span<const uint64_t> hashes, uint64_t judged, bool praised);
  // The estimated probability that this person's final feedback is right
  // (weigh_by_consistency), whether or not the option is on.
  double Consistency() const;
  // What Consistency() is estimated from: the judgements of the entries
  // judged at least twice, and the minority ones among them.
  uint64_t repeated_judgements() const { return judgements_; }
  uint64_t disagreements() const { return disagreements_; }
  // The lead a final entry needs to end an episode by itself: confirm_finals,
  // or more when weigh_by_consistency says the person is less consistent.
  int LeadToEnd() const { return lead_to_end_; }
  // 2P - 1 for an entry whose verdict leads by `lead` judgements, for a person
  // right with probability `consistency`.
  static double ConsistencyWeight(double consistency, int64_t lead);
  // The reward of one praise or scolding heard once (what a new final entry is
  // worth): +-1 with verdict values, +-1 / (1 + final_prior) with mean values.
  Reward SingleJudgement(bool positive) const;
  // The hash a final entry for t would be filed under (by state alone unless
  // final feedback is keyed on the transition): equal for keys RecordFinal
  // treats as one entry.
  uint64_t FinalKeyHash(const TransitionKey& t) const;

  // NOT_FOUND when no entry has the id.
  Status Remove(uint64_t id);
  std::vector<RewardEntry> List() const;
  // True when some entry rewards reaching `state` (Lookup may then be non-zero).
  bool Rewards(StateKey state) const;
  // True when a person's command from `state` is recorded (rc_key kTransition
  // only: state-keyed remote-control entries do not say where they came from).
  bool Teaches(StateKey state) const;
  // The entry with this id, or NOT_FOUND naming the id.
  StatusOr<RewardEntry> Entry(uint64_t id) const;
  // Entries that involve `state` (as the state reached or as the previous state).
  std::vector<RewardEntry> EntriesFor(StateKey state) const;

  size_t num_remote_control() const { return rc_.size(); }
  // Final entries whose current verdict is positive / negative.
  size_t num_positive() const;
  size_t num_negative() const;
  size_t size() const { return rc_.size() + finals_.size(); }
  void Clear();

  // Entries, counts and the id counter (not the options) to bytes and back.
  void Save(detail::ByteWriter* out) const;
  // Replaces the entries with those `in` holds. DATA_LOSS naming the entry (and
  // the model cleared) when the bytes end early, count more entries than they
  // hold, or hold a malformed transition key.
  Status Load(detail::ByteReader* in);
  // Order-independent hash of every entry.
  uint64_t Fingerprint() const;

 private:
  Status LoadEntries(detail::ByteReader* in);

  struct FinalCounts {
    uint64_t id;
    TransitionKey key;
    uint32_t positive = 0;
    uint32_t negative = 0;
    uint32_t passed_to_praise = 0;
    uint32_t passed_to_scolding = 0;
  };
  struct RcCounts {
    uint64_t id;
    TransitionKey key;  // only .state unless rc_key is kTransition
    uint32_t count = 0;
  };
  RewardKind Verdict(const FinalCounts& c) const;
  double Value(const FinalCounts& c, RewardKind verdict) const;
  // Whether an entry of these counts ends an episode by itself (confirm_finals).
  bool Ends(const FinalCounts& c, RewardKind verdict) const;
  Reward FinalReward(const FinalCounts& c, RewardKind verdict) const;
  uint64_t FinalHash(const TransitionKey& t) const;
  uint64_t RcHash(const TransitionKey& t) const;
  // Adds (sign +1) or takes away (-1) an entry's judgements and disagreements
  // from the consistency estimate, then Reweigh()s.
  void CountConsistency(const FinalCounts& c, int sign);
  // Recomputes consistency_ and lead_to_end_ from the counts and options.
  void Reweigh();
  TransitionKey RcKey(const TransitionKey& t) const;
  RewardEntry ToEntry(const RcCounts& c) const;
  const RcCounts* FindRc(const TransitionKey& t) const;
  RewardEntry ToEntry(const FinalCounts& c) const;

  RewardOptions options_;
  uint64_t next_id_ = 1;
  // Keyed by a hash of the (state or transition) key; the stored key is compared.
  std::unordered_multimap<uint64_t, RcCounts> rc_;
  // Keyed by a hash of the (state or transition) key; the stored key is compared.
  std::unordered_multimap<uint64_t, FinalCounts> finals_;
  // Over the entries judged at least twice: their judgements, and the
  // minority ones among them (weigh_by_consistency).
  uint64_t judgements_ = 0;
  uint64_t disagreements_ = 0;
  double consistency_ = 0.9;
  int lead_to_end_ = 0;
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_REWARD_MODEL_H_
