// Brain: construction, the modes, commit acknowledgements, events, shutdown.
#include "server/brain.h"

#include <variant>

#include "server/dream_job.h"

namespace aibo::server {

StatusOr<std::unique_ptr<Brain>> Brain::Create(boost::asio::io_context& io,
                                               BrainOptions options) {
  auto own_clock = std::make_unique<learning::SystemClock>();
  learning::LearnerOptions lo;
  lo.seed = options.seed;
  lo.clock = options.clock != nullptr ? options.clock : own_clock.get();
  DriverFactory factory = options.driver_factory ? options.driver_factory
                                                 : DriverFactory(MakeUnrecordedDriver);
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<LearnerDriver> driver,
                        factory(options.learner, lo));
  std::unique_ptr<Brain> brain(new Brain(io, std::move(options), std::move(driver)));
  brain->own_clock_ = std::move(own_clock);
  brain->clock_ = lo.clock;
  return brain;
}

Brain::Brain(boost::asio::io_context& io, BrainOptions options,
             std::unique_ptr<LearnerDriver> driver)
    : strand_(boost::asio::make_strand(io)),
      options_(std::move(options)),
      config_(options_.learner),
      clock_(options_.clock),
      driver_(std::move(driver)),
      started_(std::chrono::steady_clock::now()),
      mode_(options_.initial_mode),
      lease_timer_(strand_),
      action_timer_(strand_),
      queue_timer_(strand_) {}

Brain::~Brain() { dream_.reset(); }

int64_t Brain::NowMicros() const { return clock_ != nullptr ? clock_->NowMicros() : 0; }

void Brain::Publish(BrainEvent event) { options_.events->Publish(std::move(event)); }

void Brain::Fault(const std::string& what, const std::string& message,
                  uint64_t command_id) {
  Publish(FaultReported{what, message, command_id});
}

void Brain::PublishLink() {
  Publish(LinkChanged{robot_ != nullptr, robot_lost_,
                      robot_ != nullptr ? robot_->peer() : std::string()});
}

DriverAck Brain::OnCommit(Committed then) {
  auto strand = strand_;
  return [this, strand, then = std::move(then)](const Status& s) {
    boost::asio::post(strand, [this, then, s] {
      if (!s.ok()) {
        Fault("store_error",
              "the experience store could not keep an event: " + s.message(), 0);
      }
      if (then) then(s);
    });
  };
}

DriverAck Brain::TeleopReply(std::shared_ptr<TeleopUpdate> update, uint64_t seq) {
  const uint64_t generation = teleop_generation_;
  return OnCommit([this, update = std::move(update), seq, generation](const Status& s) {
    if (teleop_ == nullptr || generation != teleop_generation_) return;
    if (s.ok()) {
      if (!std::holds_alternative<std::monostate>(update->kind)) teleop_->Send(*update);
      return;
    }
    teleop_->Send(TeleopUpdate{
        seq, TeleopUpdate::Rejected{s.code(), "not recorded: " + s.message()}});
  });
}

StatusOr<Mode> Brain::SetMode(std::string_view name, Committed committed) {
  AIBO_ASSIGN_OR_RETURN(Mode to, ModeFromName(name));
  AIBO_RETURN_IF_ERROR(CheckModeTransition(mode_, to, robot_ != nullptr, dreaming()));
  const Mode from = mode_;
  if (to == Mode::kIdle || to == Mode::kOffline) {
    if (from != to)
      Interrupt(std::string("mode ") + std::string(ModeName(to)), committed);
  }
  if (committed && (from == to || !(to == Mode::kIdle || to == Mode::kOffline))) {
    boost::asio::post(strand_, [committed] { committed(Status::Ok()); });
  }
  if (from == to) return from;
  if (!TakesCommands(to)) {
    DropQueuedCommand(
        FailedPreconditionError("command: dropped before it ran: the mode changed to " +
                                std::string(ModeName(to)) + ", which takes no commands"));
  }
  mode_ = to;
  driver_->SetMode(ModeName(to));
  Publish(ModeChanged{to, from});
  return from;
}

void Brain::SetTimeouts(std::chrono::milliseconds lease,
                        std::chrono::milliseconds action) {
  options_.lease_timeout = lease;
  options_.action_timeout = action;
}

void Brain::Quiesce() {
  if (dream_ != nullptr) {
    dream_.reset();  // cancels and waits for its thread
    DreamProgress last = DreamMessage();
    last.phase = "cancelled";
    last.message = "aibod is shutting down; the table is unchanged";
    EndDream(std::move(last));
  }
  Interrupt("aibod is shutting down");
  if (teleop_ != nullptr) {
    TeleopChannel* holder = teleop_;
    DetachTeleop(holder);
    holder->Close(UnavailableError("aibod is shutting down"));
  }
  (void)driver_->Flush();
}

}  // namespace aibo::server
