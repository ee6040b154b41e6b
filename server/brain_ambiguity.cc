// Brain: the ambiguity report - final entries the person judged both ways -
// as a query over the log and as an event when feedback makes one.
#include <memory>

#include "server/brain.h"

namespace aibo::server {

StatusOr<Brain::AmbiguityQuery> Brain::Ambiguities() const {
  JudgedStepsFn read = driver_->JudgedSteps();
  if (!read) {
    return FailedPreconditionError(
        "ambiguities are read from the experience log, and this aibod keeps no "
        "experience store (set state_dir in the config file)");
  }
  // Copies, so the log is read off the strand while the learner goes on.
  auto space = std::make_shared<learning::StateSpace>(driver_->learner().state_space());
  auto model = std::make_shared<learning::RewardModel>(driver_->learner().reward_model());
  return AmbiguityQuery([read, space, model]() -> StatusOr<AmbiguityList> {
    learning::AmbiguityFinder finder(model->options(), space->num_sensors());
    AIBO_ASSIGN_OR_RETURN(JudgedStepCount count, read(&finder));
    AmbiguityList list;
    list.judgements = count.judgements;
    list.skipped = count.skipped;
    for (learning::AmbiguityReport& r : finder.Reports(*space, *model)) {
      RewardEntryInfo entry = RewardEntryInfo::Of(r.entry, space->actions());
      list.ambiguities.push_back(AmbiguityInfo{std::move(entry), std::move(r)});
    }
    return list;
  });
}

void Brain::AnnounceAmbiguity(const learning::FeedbackResult& r, bool positive) {
  if (r.reward_entry == 0) return;
  const learning::RewardModel& model = driver_->learner().reward_model();
  for (const learning::RewardEntry& e : model.EntriesFor(r.state)) {
    if (e.id != r.reward_entry) continue;
    // Two-sided from this judgement on: the first of its verdict, the other seen.
    const bool made =
        positive ? e.positive == 1 && e.negative > 0 : e.negative == 1 && e.positive > 0;
    if (!made) return;
    const std::string judged = positive ? "praised" : "scolded";
    const std::string before = positive ? "scolded" : "praised";
    Publish(AmbiguityFound{
        r.episode, RewardEntryInfo::Of(e, driver_->learner().actions()),
        positive ? "praise" : "scold",
        "reward entry " + std::to_string(e.id) + " (state " +
            std::to_string(e.key.state) + ") was " + judged + " now and " + before +
            " before: the robot cannot tell these situations apart; "
            "`aiboctl why --ambiguous` shows which sensor differed"});
    return;
  }
}

}  // namespace aibo::server
