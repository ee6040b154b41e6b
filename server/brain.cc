// Brain: construction, the modes, commit acknowledgements, events, shutdown.
#include "server/brain.h"

#include "aibo/v1/control.pb.h"
#include "aibo/v1/events.pb.h"
#include "aibo/v1/teleop.pb.h"
#include "server/dream_job.h"
#include "server/event_hub.h"

namespace aibo::server {
namespace {

class SystemClock final : public learning::Clock {
 public:
  int64_t NowMicros() const override {
    return std::chrono::duration_cast<std::chrono::microseconds>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
};

}  // namespace

StatusOr<std::unique_ptr<Brain>> Brain::Create(boost::asio::io_context& io,
                                               BrainOptions options) {
  auto own_clock = std::make_unique<SystemClock>();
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
      action_timer_(strand_) {}

Brain::~Brain() { dream_.reset(); }

int64_t Brain::NowMicros() const { return clock_ != nullptr ? clock_->NowMicros() : 0; }

void Brain::Publish(aibo::v1::Event event) { options_.hub->Publish(std::move(event)); }

void Brain::Fault(const std::string& what, const std::string& message,
                  uint64_t command_id) {
  aibo::v1::Event e;
  e.mutable_fault()->set_what(what);
  e.mutable_fault()->set_message(message);
  e.mutable_fault()->set_command_id(command_id);
  Publish(std::move(e));
}

void Brain::PublishLink() {
  aibo::v1::Event e;
  e.mutable_link()->set_linked(robot_ != nullptr);
  e.mutable_link()->set_lost(robot_lost_);
  if (robot_ != nullptr) e.mutable_link()->set_peer(robot_->peer());
  Publish(std::move(e));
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

DriverAck Brain::TeleopReply(std::shared_ptr<aibo::v1::TeleopUpdate> update,
                             uint64_t seq) {
  const uint64_t generation = teleop_generation_;
  return OnCommit([this, update = std::move(update), seq, generation](const Status& s) {
    if (teleop_ == nullptr || generation != teleop_generation_) return;
    if (s.ok()) {
      if (update->kind_case() != aibo::v1::TeleopUpdate::KIND_NOT_SET)
        teleop_->Send(*update);
      return;
    }
    aibo::v1::TeleopUpdate u;
    u.set_seq(seq);
    u.mutable_rejected()->set_code(static_cast<int>(s.code()));
    u.mutable_rejected()->set_message("not recorded: " + s.message());
    teleop_->Send(u);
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
  if (!TakesCommands(to)) queued_command_.reset();
  mode_ = to;
  driver_->SetMode(ModeName(to));
  aibo::v1::Event e;
  e.mutable_mode()->set_mode(std::string(ModeName(to)));
  e.mutable_mode()->set_previous(std::string(ModeName(from)));
  Publish(std::move(e));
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
    aibo::v1::DreamProgress last = DreamMessage();
    last.set_phase("cancelled");
    last.set_message("aibod is shutting down; the table is unchanged");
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
