#include "server/detail/sensor_values.h"

#include <cmath>
#include <string>
#include <variant>

#include "common/quote.h"

namespace aibo::server {

Status ValuesFrom(const learning::StateSpace& space,
                  const std::vector<SensorReading>& values, std::string_view field,
                  std::vector<double>* raw) {
  raw->resize(space.num_sensors());
  for (int i = 0; i < space.num_sensors(); ++i) {
    const std::string& name = space.sensor(i).name;
    const SensorReading* found = nullptr;
    for (const auto& v : values) {
      if (v.name == name) {
        found = &v;
        break;
      }
    }
    const std::string where = std::string(field) + ": sensor '" + name + "'";
    if (found == nullptr) return InvalidArgumentError(where + " is missing");
    if (const auto* r = std::get_if<int64_t>(&found->value)) {
      (*raw)[i] = static_cast<double>(*r);
    } else if (const auto* real = std::get_if<double>(&found->value)) {
      if (std::isnan(*real)) return InvalidArgumentError(where + " is NaN");
      if (!std::isfinite(*real)) return InvalidArgumentError(where + " is infinite");
      (*raw)[i] = *real;
    } else if (const auto* text = std::get_if<std::string>(&found->value)) {
      return InvalidArgumentError(where + " is not a number: '" + QuoteForError(*text) +
                                  "'");
    } else {
      return InvalidArgumentError(where + " has no value");
    }
  }
  return Status::Ok();
}

}  // namespace aibo::server
