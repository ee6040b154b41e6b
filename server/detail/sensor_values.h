// The learner's raw sensor values from named readings (a frame, a policy query).
// A pure function; safe from any thread.
#ifndef AIBO_SERVER_DETAIL_SENSOR_VALUES_H_
#define AIBO_SERVER_DETAIL_SENSOR_VALUES_H_

#include <string_view>
#include <vector>

#include "common/status.h"
#include "learning/state_space.h"
#include "server/brain_types.h"

namespace aibo::server {

// Fills *raw in sensor order from `values`; INVALID_ARGUMENT names `field` and
// the sensor that is missing, has no value, or is NaN, infinite or unparsed.
Status ValuesFrom(const learning::StateSpace& space,
                  const std::vector<SensorReading>& values, std::string_view field,
                  std::vector<double>* raw);

}  // namespace aibo::server

#endif  // AIBO_SERVER_DETAIL_SENSOR_VALUES_H_
