// The learner's random numbers: the project's seedable Rng (common/rng.h),
// handed in through LearnerOptions so a run is reproducible from its seed.
#ifndef AIBO_LEARNING_RNG_H_
#define AIBO_LEARNING_RNG_H_

#include "common/rng.h"

namespace aibo::learning {
using aibo::Rng;
}  // namespace aibo::learning

#endif  // AIBO_LEARNING_RNG_H_
