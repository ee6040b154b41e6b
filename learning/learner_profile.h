// LearnerProfile: named sets of learning parameters, so that a configuration
// states only its task - the sensors and their discretizers, the actions, the
// memory length - and not the knobs of the learner.
//
//  - kRecommended fixes every learning parameter (LearnerProfileKeys lists
//    them by their [learner] names): Watkins Q(lambda) with alpha 0.3, gamma
//    0.95, lambda 0.9, a softmax of beta 50, one instant replay of a taught
//    transition, r_rc 0.2, final feedback and remote-control rewards keyed on
//    the transition, conflicts decided by evidence counts, no final entry
//    where the episode had already been, a final entry that ends an episode
//    by itself only once its verdict leads by two judgements
//    (confirm_finals), a person's command never judged by a learnt final
//    entry (finals_judge_commands false), untried actions ranked below the
//    taught ones where the person has commanded (untried_below_taught),
//    final entries outvoted by the episodes that went on past them to the
//    other verdict (count_passages), final evidence weighed by how
//    consistent the person's own feedback has been (weigh_by_consistency),
//    and states that learnt nothing valued
//    by their learnt neighbours along every sensor (FillSensors) - unless the
//    task names the sensors itself; and a person's praise and scolding
//    credited for a delay of 0.2-2 s (kPersonDelay), unless the configuration
//    says how late its person is (feedback_delay_ms: a person's property, not
//    a learning parameter). Every sensor, not only the ordered ones:
//    for a state with no values at all, what the state one bin away learnt is
//    a better guess than the uniform choice of the initial values, also when
//    that bin is another situation (measured: the behaviour sequence's
//    unvisited ball states, experiments/NOTEBOOK.md). Its dreams
//    (ApplyDreamProfile) replay the stored episodes and then sweep the learnt
//    model, with no RBF blend and no fading memory: a blend assumes the
//    behaviour changes smoothly across bins, which a new behaviour need not.
//  - kThesis is the thesis's learner (chapters 3-5): state-keyed final and
//    remote-control rewards, negative precedence, no evidence counts, no
//    neighbour values, feedback judging the step it arrives at. The thesis itself changed alpha, beta, r_rc and
//    instant learning from test to test (5.2.3, 5.3.2, 5.4.2), so those stay
//    the configuration's to give (its defaults: 5.3's); everything else is
//    fixed. Dreaming is left to the configuration (the thesis dreamt with and
//    without RBF).
//  - kCustom fixes nothing: every parameter is the configuration's.
//
// The profile is a configuration-file notion: ApplyProfile turns it into a
// plain LearnerConfig, and the learner never sees it.
#ifndef AIBO_LEARNING_LEARNER_PROFILE_H_
#define AIBO_LEARNING_LEARNER_PROFILE_H_

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "learning/dreamer.h"
#include "learning/learner_config.h"

namespace aibo::learning {

enum class LearnerProfile : uint8_t { kCustom = 0, kRecommended = 1, kThesis = 2 };

std::string_view LearnerProfileName(LearnerProfile profile);
// "recommended", "thesis" or "custom"; INVALID_ARGUMENT naming the three.
StatusOr<LearnerProfile> LearnerProfileFromName(std::string_view name);

// The [learner] keys the profile fixes: a configuration that uses the profile
// and sets one of them is refused (FixedByProfile says how).
std::span<const std::string_view> LearnerProfileKeys(LearnerProfile profile);
// INVALID_ARGUMENT "learner.<key> is fixed by profile \"<name>\" ..." when the
// profile fixes `key`; OK otherwise.
Status FixedByProfile(LearnerProfile profile, std::string_view key);

// The sensors the recommended profile fills unvisited states along when the
// task names none: all of them, in the task's order (none when the state
// space is too large for mixed-radix keys, which neighbours need).
std::vector<std::string> FillSensors(const LearnerConfig& config);

// Sets every parameter the profile fixes in *config; the task (kind, sensors,
// actions, memory_length) is kept. `gave(key)` says whether the configuration
// set a [learner] key itself: with kRecommended, fill_unvisited becomes
// FillSensors unless it gave its own; with kThesis, alpha, beta, r_rc and
// instant_replays take 5.3's values (0.3, 50, 0.1, 1) unless given.
void ApplyProfile(LearnerProfile profile,
                  const std::function<bool(std::string_view key)>& gave,
                  LearnerConfig* config);
// Sets what a dream does - RBF, fading memory, model replay - to the
// profile's (kRecommended) or to the dreamer's own defaults (kThesis,
// kCustom, whose configuration may then set them); a dream's budget (passes,
// tolerance, planning updates, threads) is left alone.
void ApplyDreamProfile(LearnerProfile profile, DreamOptions* options);

// Every learning parameter's [learner] key (the recommended profile's keys);
// not the task's keys (kind, memory_length, actions, sensors, fill_unvisited)
// nor "profile".
std::span<const std::string_view> LearningParameterKeys();

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_LEARNER_PROFILE_H_
