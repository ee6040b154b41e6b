// Fakes of the brain's channels (server/brain.h): each records what the brain
// sent it, for a test to check.
//
// Not thread-safe: use them from the thread that runs the brain's io_context.
#ifndef AIBO_TESTS_FAKES_FAKE_CHANNELS_H_
#define AIBO_TESTS_FAKES_FAKE_CHANNELS_H_

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"
#include "server/brain.h"
#include "server/brain_types.h"

namespace aibo::server {

// The robot side: every command the brain sent, in order.
class FakeRobotChannel final : public RobotChannel {
 public:
  explicit FakeRobotChannel(std::string peer = "fake-robot") : peer_(std::move(peer)) {}
  void Send(const RobotCommand& command) override { sent.push_back(command); }
  std::string peer() const override { return peer_; }

  std::vector<RobotCommand> sent;

 private:
  std::string peer_;
};

// The teleop client: every update the brain sent, and the status it closed
// the stream with (if it did).
class FakeTeleopChannel final : public TeleopChannel {
 public:
  explicit FakeTeleopChannel(std::string peer = "fake-teleop") : peer_(std::move(peer)) {}
  void Send(const TeleopUpdate& update) override { sent.push_back(update); }
  void Close(const Status& status) override { closed = status; }
  std::string peer() const override { return peer_; }

  std::vector<TeleopUpdate> sent;
  std::optional<Status> closed;

 private:
  std::string peer_;
};

}  // namespace aibo::server

#endif  // AIBO_TESTS_FAKES_FAKE_CHANNELS_H_
