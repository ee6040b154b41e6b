// Judge: the person's idea of the wanted behaviour (scenario.h, Behaviour),
// applied step by step. It says which action the person wants now (what they
// teach by remote control), when they should speak (Mary's "Go ahead!"), and
// judges each action the robot performed: continue, success or failure, with
// a reason a person can read.
//
// One episode at a time: StartEpisode(), then for every action the robot
// performed, Step(). Wanted() may be asked between steps. Not thread-safe.
#ifndef AIBO_CLIENTS_TEACHER_JUDGE_H_
#define AIBO_CLIENTS_TEACHER_JUDGE_H_

#include <string>

#include "clients/teacher/condition.h"
#include "clients/teacher/scenario.h"

namespace aibo::teacher {

// Ground truth the senses do not show.
struct WorldFacts {
  bool wall_hit = false;
  bool in_yard = true;
};

struct Verdict {
  enum class Kind { kContinue, kSuccess, kFailure };
  Kind kind = Kind::kContinue;
  std::string reason;
  bool done() const { return kind != Kind::kContinue; }
};

class Judge {
 public:
  // `behaviour` is not owned and must outlive the judge.
  explicit Judge(const Behaviour* behaviour);

  void StartEpisode();
  // The action the person wants in `now` (-1: no rule applies, any will do).
  int Wanted(const Senses& now);
  // The robot performed `action` in `before` and reached `after`. With
  // `tolerated` (a person is about to correct it) a wrong action is neither a
  // failure nor progress.
  Verdict Step(const Senses& before, int action, const Senses& after,
               const WorldFacts& facts, bool tolerated = false);
  // A voice id the person should say now (once per hold), or -1.
  int TakeSay();

  int steps() const { return steps_; }
  // The active rule's name, or "" when none applies.
  std::string rule() const;

 private:
  void Select(const Senses& senses);
  void Begin(int rule);
  // The wanted action of the active rule; -1 when its pattern is complete or
  // no rule is active. Releases the hold when `until` holds in `senses`.
  int Expected(const Senses& senses);
  bool Complete() const;

  const Behaviour* behaviour_;
  int active_ = -1;
  int pos_ = 0;   // actions done in the active rule, holds not counted
  int held_ = 0;  // hold actions done
  bool released_ = false;
  bool said_ = false;
  int steps_ = 0;
  int out_of_yard_ = 0;
};

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_JUDGE_H_
