// ActionMap: the bridge's configuration of what each of the thesis's 24 actions
// sends to the robot, and which touches and phrases mean praise or scolding.
//
// Loaded from a TOML file (deploy/actions-ers210.toml):
//
//   [actions]                      # every one of the 24 snake_case names
//   do_nothing = ""                # "" = send nothing
//   walk_forward = "PLAY:ACTION:WALK:0:200"
//   ...
//   [feedback]
//   praise_touch = ["Head_Pat"]    # latched touch variables
//   scold_touch  = ["Back_ON"]
//   praise_voice = [20, 21]        # AU_Voice_ID values, 0..69
//   scold_voice  = [22, 23]
//
// Errors name the file, the key and what is wrong: an unknown or missing
// action, a value of the wrong type, a command R-CODE cannot take (too long,
// a line break), a touch or voice that means both praise and scolding.
//
// Thread-safety: immutable after loading; safe to share.
#ifndef AIBO_RCODE_BRIDGE_ACTION_MAP_H_
#define AIBO_RCODE_BRIDGE_ACTION_MAP_H_

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "learning/actions.h"

namespace aibo::rcode {

enum class Feedback { kNone, kPraise, kScold };

// A latched touch variable read as 1, e.g. "Head_Pat".
struct TouchEvent {
  std::string sensor;
};
// A recognised phrase: AU_Voice latched with this AU_Voice_ID.
struct VoiceEvent {
  int voice_id = 0;
};

class ActionMap {
 public:
  // The R-CODE statement for the action; nullopt when it sends nothing.
  const std::optional<std::string>& CommandFor(learning::ActionId id) const {
    return commands_[static_cast<size_t>(id)];
  }

  Feedback FeedbackFor(const TouchEvent& e) const;
  Feedback FeedbackFor(const VoiceEvent& e) const;

  // Every touch variable that means praise or scolding, praise first: what
  // the bridge polls.
  std::vector<std::string> TouchSensors() const;

  const std::vector<std::string>& praise_touch() const { return praise_touch_; }
  const std::vector<std::string>& scold_touch() const { return scold_touch_; }
  const std::vector<int>& praise_voice() const { return praise_voice_; }
  const std::vector<int>& scold_voice() const { return scold_voice_; }

 private:
  friend StatusOr<ActionMap> ParseActionMap(std::string_view, std::string_view);

  std::array<std::optional<std::string>, learning::kNumActions> commands_;
  std::vector<std::string> praise_touch_, scold_touch_;
  std::vector<int> praise_voice_, scold_voice_;
};

// Errors: NOT_FOUND when the file does not exist; INVALID_ARGUMENT for a TOML
// syntax error or any of the errors above, the message starting with path.
StatusOr<ActionMap> LoadActionMap(const std::string& path);

// As LoadActionMap, from TOML text; source names it in errors.
StatusOr<ActionMap> ParseActionMap(std::string_view toml_text, std::string_view source);

}  // namespace aibo::rcode

#endif  // AIBO_RCODE_BRIDGE_ACTION_MAP_H_
