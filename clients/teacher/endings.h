// Endings: the person's view of an episode the robot ended itself, by reaching
// a final entry it had learnt. The robot then ends the episode before the
// person can praise or scold it, so feedback never reaches that entry again:
// a final entry stored by mistake (a reversed praise or scolding, a timeout)
// stays. The thesis deleted such wrong final states by hand; with
// `teacher.remove_wrong_endings` the scripted person does the same through
// Policy.DeleteRewardEntry whenever they disagree with the robot's verdict.
#ifndef AIBO_CLIENTS_TEACHER_ENDINGS_H_
#define AIBO_CLIENTS_TEACHER_ENDINGS_H_

#include <cstdint>
#include <optional>

#include "clients/teacher/judge.h"

namespace aibo::v1 {
class ListRewardEntriesReply;
}

namespace aibo::teacher {

// Whether the person disagrees with the robot ending an episode itself:
// `robot_positive` is the robot's verdict (it reached a positive final entry),
// `step` the judge's verdict of the action that reached it. A positive ending
// is wrong unless that action completed the behaviour; a negative one is
// wrong unless the action was itself a failure. `tolerated`: the action was
// the robot's own while a person's correction was on its way (combined mode),
// so the judge did not rate it: a positive ending is still wrong (the action
// completed nothing), a negative one is left alone.
bool WrongEnding(bool robot_positive, Verdict::Kind step, bool tolerated);

// What the person says right after the robot ended an episode itself
// (`teacher.judge_endings`; aibod takes it as a judgement of that ending), as
// they judge any episode: praise when the action completed the behaviour,
// whatever the robot made of it; otherwise scolding - unless the ending was
// negative and the action was just the one they wanted (`right`: or one they
// were about to correct, so not held against the robot). Then nothing fits:
// praise would make an unfinished behaviour a success, and scolding would
// confirm the mistaken entry.
enum class EndingJudgement { kPraise, kScold, kNone };
EndingJudgement JudgeEndingOf(bool robot_positive, Verdict::Kind step, bool right);

// Whether the ending of episode `ended`, which the robot reached itself, is
// still the one feedback would judge once the person holds the robot still,
// from aibod's status: the running `episode` and the steps it has completed.
// Only while the episode begun since (ended + 1) has made no step. A step, or
// a later episode ended as well (the robot ended the next one at its first
// step before it was stopped), means the moment has passed: aibod would take
// the feedback as the running episode's, or judge the later ending.
bool EndingStillOpen(uint64_t ended, uint64_t episode, uint32_t step);

// The last transition of an episode, as the learner keyed it.
struct EndingKey {
  uint64_t previous = 0;  // state before the last action
  int action_id = -1;     // aibo.v1 action id of the last action
  uint64_t state = 0;     // the state it reached
};

// The id of the final entry of the robot's verdict (positive or negative) that
// `key` reaches: an entry keyed on this transition, else one keyed on the
// reached state alone. nullopt when none is listed.
std::optional<uint64_t> FindEndingEntry(const v1::ListRewardEntriesReply& entries,
                                        const EndingKey& key, bool robot_positive);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_ENDINGS_H_
