// The Control calls the soak makes, as aiboctl makes them: a mode change, a
// dream, the learner's status.
#ifndef AIBO_BENCH_SOAK_CONTROL_H_
#define AIBO_BENCH_SOAK_CONTROL_H_

#include <string>

#include "aibo/v1/control.grpc.pb.h"
#include "bench/soak/soak_common.h"

namespace aibo::soak {

// SetMode with a 10 s deadline.
grpc::Status SetMode(v1::Control::Stub* control, const std::string& mode);

// One dream through Control, as `aiboctl dream start` runs it; its last
// progress message, or the call's error. *installed: whether its table was.
std::string Dream(v1::Control::Stub* control, bool* installed);

// What the learner holds, for reading memory growth against (empty when the
// call fails).
v1::StatusReply LearnerStatus(v1::Control::Stub* control);

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_CONTROL_H_
