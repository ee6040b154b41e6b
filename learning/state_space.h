// StateSpace: which sensors make up the state, how each is discretized, how long
// the short-term memory is, and how all of it packs into a 64-bit StateKey.
//
// The key is mixed radix (sensor bins, then memory slots with |A|+1 symbols each,
// the extra one meaning "empty") when the product of radices fits in 64 bits,
// and a strong hash of the digits otherwise; in hashed mode every new key is
// checked against a second hash and collisions are counted.
//
// Thread-safety: const methods are safe to call concurrently except Encode and
// Discretize, which update the clamp and collision counters; one owner calls those.
#ifndef AIBO_LEARNING_STATE_SPACE_H_
#define AIBO_LEARNING_STATE_SPACE_H_

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/status.h"
#include "learning/actions.h"
#include "learning/discretizer.h"
#include "learning/short_term_memory.h"

namespace aibo::learning {

using StateKey = uint64_t;

// A sensor that is irrelevant while another sensor's bin says so reads a preset
// bin instead of its value: ball distance and angles while no ball is seen.
struct SensorMask {
  std::string gate;    // name of the sensor that decides relevance
  int gate_bin = 0;    // while the gate reads this bin, this sensor is masked
  int preset_bin = 0;  // the bin a masked sensor reads
};

struct SensorSpec {
  std::string name;  // R-CODE variable name, e.g. "Distance", "Pink_Ball_D"
  Discretizer discretizer;
  std::optional<SensorMask> mask;
};

// One reading by name, as the bridge delivers it.
struct SensorReading {
  std::string name;
  double value = 0;
};
using SensorFrame = std::vector<SensorReading>;

class StateSpace {
 public:
  static constexpr size_t kMaxSensors = 64;

  // INVALID_ARGUMENT on duplicate sensor names, a mask naming an unknown or later
  // sensor... (any order is fine), a preset bin out of range, or memory length
  // outside 0..10.
  static StatusOr<StateSpace> Create(std::vector<SensorSpec> sensors, ActionSet actions,
                                     int memory_length);

  int num_sensors() const { return static_cast<int>(sensors_.size()); }
  const SensorSpec& sensor(int i) const { return sensors_[i]; }
  const std::vector<SensorSpec>& sensors() const { return sensors_; }
  const ActionSet& actions() const { return actions_; }
  int memory_length() const { return memory_length_; }
  // Index of the sensor called `name`, or -1.
  int SensorIndex(std::string_view name) const;

  // The thesis's complexity figure: product of sensor radices x |A|^M x |A|
  // (Figures 19, 21, 24). Counts memory with |A| symbols, as the thesis does.
  double Complexity() const;
  bool hashed() const { return hashed_; }

  // Raw values in sensor order from a named frame. INVALID_ARGUMENT names the
  // first missing sensor. Extra readings are ignored.
  StatusOr<std::vector<double>> ValuesFromFrame(const SensorFrame& frame) const;

  // Discretizes raw values (in sensor order) into bins, applying masks.
  // INVALID_ARGUMENT, naming the sensor, on NaN or infinity or a wrong count.
  // Out-of-range values clamp and are counted per sensor.
  Status Discretize(std::span<const double> raw, std::span<int> bins);
  StateKey Key(std::span<const int> bins, const ShortTermMemory& memory);
  StatusOr<StateKey> Encode(std::span<const double> raw, const ShortTermMemory& memory);

  // Inverse of Key in mixed-radix mode: fills bins and memory. FAILED_PRECONDITION
  // when hashed; INVALID_ARGUMENT, naming the key, when no bins and memory have
  // it (past the last state, or a memory with an empty slot newer than a full
  // one).
  Status Decode(StateKey key, std::span<int> bins, ShortTermMemory* memory) const;
  // The key of the state that differs from `key` only in sensor i's bin, moved by
  // delta; nullopt when that bin would leave the sensor's range. Masks are not
  // applied: the neighbour of a masked state may be one no frame can produce.
  // REQUIRES: !hashed(), 0 <= i < num_sensors().
  std::optional<StateKey> Neighbour(StateKey key, int i, int delta) const;

  // How many values of sensor i were clamped so far.
  uint64_t clamped(int i) const { return clamped_[i]; }
  uint64_t collisions() const { return collisions_; }

 private:
  StateSpace() = default;

  std::vector<SensorSpec> sensors_;
  std::vector<int> mask_gate_;  // gate sensor index per sensor, or -1
  ActionSet actions_;
  int memory_length_ = 0;
  bool hashed_ = false;
  std::vector<uint64_t> place_;  // mixed-radix place value per digit
  std::vector<uint64_t> clamped_;
  uint64_t collisions_ = 0;
  std::unordered_map<StateKey, uint64_t> fingerprints_;  // hashed mode only
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_STATE_SPACE_H_
