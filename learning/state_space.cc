#include "learning/state_space.h"

#include <cmath>

#include "learning/detail/hash.h"
#include "learning/detail/uint128.h"

namespace aibo::learning {
namespace {

using detail::Mix64;

uint64_t HashDigits(std::span<const int> bins, const ShortTermMemory& memory,
                    uint64_t seed) {
  uint64_t h = seed;
  for (int b : bins) h = Mix64(h ^ (static_cast<uint64_t>(b) + 0x9E3779B97F4A7C15ull));
  for (int i = 0; i < memory.length(); ++i) {
    h = Mix64(h ^ (static_cast<uint64_t>(memory.at(i) + 1) + 0x632BE59BD9B4E019ull));
  }
  return h;
}

}  // namespace

StatusOr<StateSpace> StateSpace::Create(std::vector<SensorSpec> sensors,
                                        ActionSet actions, int memory_length) {
  if (memory_length < 0 || memory_length > ShortTermMemory::kMaxLength) {
    return InvalidArgumentError("memory length must be in 0..10, got " +
                                std::to_string(memory_length));
  }
  if (sensors.size() > kMaxSensors) {
    return InvalidArgumentError("at most " + std::to_string(kMaxSensors) +
                                " sensors make a state, got " +
                                std::to_string(sensors.size()));
  }
  StateSpace space;
  space.actions_ = std::move(actions);
  space.memory_length_ = memory_length;
  for (size_t i = 0; i < sensors.size(); ++i) {
    if (sensors[i].name.empty()) return InvalidArgumentError("a sensor has no name");
    for (size_t j = 0; j < i; ++j) {
      if (sensors[j].name == sensors[i].name) {
        return InvalidArgumentError("sensor '" + sensors[i].name + "' is listed twice");
      }
    }
  }
  space.sensors_ = std::move(sensors);
  for (const SensorSpec& s : space.sensors_) {
    int gate = -1;
    if (s.mask) {
      gate = space.SensorIndex(s.mask->gate);
      if (gate < 0) {
        return InvalidArgumentError(
            "sensor '" + s.name + "' is masked by unknown sensor '" + s.mask->gate + "'");
      }
      if (space.sensors_[gate].mask) {
        return InvalidArgumentError("sensor '" + s.name + "' is masked by '" +
                                    s.mask->gate + "', which is itself masked");
      }
      if (s.mask->gate_bin < 0 ||
          s.mask->gate_bin >= space.sensors_[gate].discretizer.radix()) {
        return InvalidArgumentError("mask of sensor '" + s.name + "': gate bin " +
                                    std::to_string(s.mask->gate_bin) +
                                    " is not a bin of '" + s.mask->gate + "'");
      }
      if (s.mask->preset_bin < 0 || s.mask->preset_bin >= s.discretizer.radix()) {
        return InvalidArgumentError("mask of sensor '" + s.name + "': preset bin " +
                                    std::to_string(s.mask->preset_bin) +
                                    " is outside 0.." +
                                    std::to_string(s.discretizer.radix() - 1));
      }
    }
    space.mask_gate_.push_back(gate);
  }
  space.clamped_.assign(space.sensors_.size(), 0);

  // Place values; overflow of the radix product switches to hashed keys.
  detail::uint128 place = 1;
  const detail::uint128 kLimit = ~uint64_t{0};
  auto add_digit = [&](uint64_t radix) {
    space.place_.push_back(static_cast<uint64_t>(place));
    place *= radix;
    if (place > kLimit) space.hashed_ = true;
  };
  for (const SensorSpec& s : space.sensors_) {
    if (!space.hashed_) add_digit(s.discretizer.radix());
  }
  for (int i = 0; i < memory_length && !space.hashed_; ++i) {
    add_digit(space.actions_.size() + 1);
  }
  if (space.hashed_) space.place_.clear();
  return space;
}

int StateSpace::SensorIndex(std::string_view name) const {
  for (size_t i = 0; i < sensors_.size(); ++i) {
    if (sensors_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

double StateSpace::Complexity() const {
  double c = 1;
  for (const SensorSpec& s : sensors_) c *= s.discretizer.radix();
  c *= std::pow(static_cast<double>(actions_.size()), memory_length_);
  return c * actions_.size();
}

StatusOr<std::vector<double>> StateSpace::ValuesFromFrame(
    const SensorFrame& frame) const {
  std::vector<double> values(sensors_.size());
  std::vector<bool> seen(sensors_.size(), false);
  for (const SensorReading& r : frame) {
    const int i = SensorIndex(r.name);
    if (i < 0) continue;
    values[i] = r.value;
    seen[i] = true;
  }
  for (size_t i = 0; i < sensors_.size(); ++i) {
    if (!seen[i]) {
      return InvalidArgumentError("sensor frame is missing sensor '" + sensors_[i].name +
                                  "'");
    }
  }
  return values;
}

Status StateSpace::Discretize(std::span<const double> raw, std::span<int> bins) {
  if (raw.size() != sensors_.size() || bins.size() != sensors_.size()) {
    return InvalidArgumentError("expected " + std::to_string(sensors_.size()) +
                                " sensor values, got " + std::to_string(raw.size()));
  }
  for (size_t i = 0; i < sensors_.size(); ++i) {
    if (!std::isfinite(raw[i])) {
      return InvalidArgumentError("sensor '" + sensors_[i].name + "' is " +
                                  (std::isnan(raw[i]) ? "NaN" : "infinite") +
                                  ", not a reading");
    }
  }
  // Gates first (they are never masked themselves), then masked sensors.
  for (size_t i = 0; i < sensors_.size(); ++i) {
    if (mask_gate_[i] >= 0) continue;
    bool clamped = false;
    bins[i] = sensors_[i].discretizer.Bin(raw[i], &clamped);
    clamped_[i] += clamped;
  }
  for (size_t i = 0; i < sensors_.size(); ++i) {
    const int gate = mask_gate_[i];
    if (gate < 0) continue;
    if (bins[gate] == sensors_[i].mask->gate_bin) {
      bins[i] = sensors_[i].mask->preset_bin;
      continue;
    }
    bool clamped = false;
    bins[i] = sensors_[i].discretizer.Bin(raw[i], &clamped);
    clamped_[i] += clamped;
  }
  return Status::Ok();
}

StateKey StateSpace::Key(std::span<const int> bins, const ShortTermMemory& memory) {
  if (!hashed_) {
    uint64_t key = 0;
    size_t d = 0;
    for (; d < bins.size(); ++d) key += place_[d] * static_cast<uint64_t>(bins[d]);
    for (int i = 0; i < memory_length_; ++i, ++d) {
      key += place_[d] * static_cast<uint64_t>(memory.at(i) + 1);
    }
    return key;
  }
  const StateKey key = HashDigits(bins, memory, 0x5EED5EED5EED5EEDull);
  const uint64_t check = HashDigits(bins, memory, 0xC0FFEE1234567890ull);
  auto [it, inserted] = fingerprints_.emplace(key, check);
  if (!inserted && it->second != check) ++collisions_;
  return key;
}

StatusOr<StateKey> StateSpace::Encode(std::span<const double> raw,
                                      const ShortTermMemory& memory) {
  int bins[kMaxSensors];
  std::span<int> out(bins, sensors_.size());
  AIBO_RETURN_IF_ERROR(Discretize(raw, out));
  return Key(out, memory);
}

Status StateSpace::Decode(StateKey key, std::span<int> bins,
                          ShortTermMemory* memory) const {
  if (hashed_) return FailedPreconditionError("hashed state keys cannot be decoded");
  if (bins.size() != sensors_.size()) return InvalidArgumentError("wrong bin count");
  const StateKey given = key;
  size_t d = 0;
  for (; d < sensors_.size(); ++d) {
    const uint64_t radix = sensors_[d].discretizer.radix();
    bins[d] = static_cast<int>(key % radix);
    key /= radix;
  }
  ShortTermMemory m(memory_length_);
  int slots[ShortTermMemory::kMaxLength];
  for (int i = 0; i < memory_length_; ++i) {
    const uint64_t radix = actions_.size() + 1;
    slots[i] = static_cast<int>(key % radix) - 1;
    key /= radix;
    if (i > 0 && slots[i] >= 0 && slots[i - 1] < 0) {
      return InvalidArgumentError("state key " + std::to_string(given) +
                                  " is no state: its memory has an empty slot newer "
                                  "than a full one");
    }
  }
  if (key != 0) {
    return InvalidArgumentError("state key " + std::to_string(given) +
                                " is past this state space's last state");
  }
  for (int i = memory_length_ - 1; i >= 0; --i) {
    if (slots[i] >= 0) m.Push(slots[i]);
  }
  // Pushing oldest-first leaves empty slots at the old end, as the live memory does.
  *memory = m;
  return Status::Ok();
}

std::optional<StateKey> StateSpace::Neighbour(StateKey key, int i, int delta) const {
  const uint64_t radix = sensors_[i].discretizer.radix();
  const int64_t bin = static_cast<int64_t>((key / place_[i]) % radix);
  const int64_t moved = bin + delta;
  if (moved < 0 || moved >= static_cast<int64_t>(radix)) return std::nullopt;
  return key + place_[i] * static_cast<uint64_t>(moved) -
         place_[i] * static_cast<uint64_t>(bin);
}

}  // namespace aibo::learning
