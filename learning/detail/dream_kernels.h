// The generalization kernels of a dream (learning/dreamer.h): for every state,
// the visited states whose updates reach it and with what weight, from the RBF
// kernel along each continuous sensor (thesis section 3.3.3) and the fading
// short-term memory (section 7.2). Stateless functions; not thread-safe over
// one Work.
#ifndef AIBO_LEARNING_DETAIL_DREAM_KERNELS_H_
#define AIBO_LEARNING_DETAIL_DREAM_KERNELS_H_

#include <vector>

#include "learning/detail/dream_encoding.h"
#include "learning/detail/dream_work.h"
#include "learning/dreamer.h"

namespace aibo::learning::detail {

// Fills w->in_begin and w->in for every state of *w, interning through `enc` the
// neighbours generalization adds (they follow the visited states). REQUIRES: w
// was flattened by `enc`; seen_actions as Flatten left it.
void BuildGeneralization(const DreamOptions& o, const std::vector<bool>& seen_actions,
                         Encoder* enc, Work* w);

}  // namespace aibo::learning::detail

#endif  // AIBO_LEARNING_DETAIL_DREAM_KERNELS_H_
