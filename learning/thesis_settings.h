// The learner settings of the thesis's three tests (sections 5.2.3, 5.3.2, 5.4.2),
// as ready-made configs: the reference the experiments and tests start from.
#ifndef AIBO_LEARNING_THESIS_SETTINGS_H_
#define AIBO_LEARNING_THESIS_SETTINGS_H_

#include "learning/learner_config.h"

namespace aibo::learning {

// Learning test: Distance, Pink_Ball_D/H/V, Head_Tilt, Head_Pan in three equal
// bins each, Pink_Ball 0/1, 13 actions, memory 2, alpha 0.4, beta 9, r_rc 0.1.
LearnerConfig LearningTestConfig();
// Behaviour sequence test: Pink_Ball only, all 24 actions, memory 3, alpha 0.3,
// beta 50, r_rc 0.1.
LearnerConfig BehaviourSequenceConfig();
// Andy's test: Pink_Ball, Pink_Ball_D (4 slots, masked while no ball is seen),
// Pink_Ball_H (3 bins, masked likewise), voice "Go ahead!" (ID 37) as 0/1,
// Distance (4 slots), all 24 actions, memory `memory_length` (the thesis says 3;
// its complexity figure, Figure 24, counts 2), r_rc 0.2.
LearnerConfig AndysTestConfig(int memory_length = 3);

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_THESIS_SETTINGS_H_
