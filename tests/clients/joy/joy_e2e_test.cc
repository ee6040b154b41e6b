// aibo-joy end to end: the real aibod (daemon_harness) in teach mode (and
// online) with a robot standing in on RobotLink, the pad loop driven through
// SDL's virtual joystick API (headless: SDL's dummy video and audio drivers),
// and the aibo-joy binary itself on a pseudo-terminal (keyboard mode, a second
// client). Every stop must reach the robot as a RobotCommand with `stop` set
// (aibod sends one when it abandons an action in flight), exactly once, and
// the person sees aibod's Stopped answer.
#include <SDL.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "clients/common/token_file.h"
#include "clients/joy/joy_app.h"
#include "clients/joy/teleop_session.h"
#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;

// kDoNothing (daemon_harness.h) is what a stop sent before Teleop had Stop.
constexpr int kPraiseButton = SDL_CONTROLLER_BUTTON_RIGHTSHOULDER;
constexpr int kStopButton = SDL_CONTROLLER_BUTTON_BACK;
constexpr int kDeadman = SDL_CONTROLLER_BUTTON_LEFTSHOULDER;
constexpr char kTeleopStop[] = "teleop stop";  // aibod's reason on the robot's Stop
// Long enough that a stop finds the action running; shorter than the test
// config's action_timeout_ms (4000), so no timeout stops it instead.
constexpr milliseconds kLongAction{3000};

// The robot's side of RobotLink: a sensor frame every 50 ms, and every action
// finished action_time() after it arrives unless a Stop abandons it first.
// Records the actions it was told to do and the stops.
class StandInRobot {
 public:
  explicit StandInRobot(const std::shared_ptr<grpc::Channel>& channel)
      : link_(channel), thread_([this] { Loop(); }) {}
  ~StandInRobot() {
    done_ = true;
    thread_.join();
  }
  // How long the actions that arrive from now on take.
  void SetActionTime(milliseconds t) { action_ms_ = static_cast<int>(t.count()); }
  // The next action the robot was told to do; nullopt after `timeout`.
  std::optional<v1::ActionCommand> NextCommand(
      milliseconds timeout = milliseconds(10000)) {
    return commands_.WaitFor([](const v1::ActionCommand&) { return true; }, timeout);
  }
  // The next action's id; nullopt after `timeout`.
  std::optional<int> NextAction(milliseconds timeout = milliseconds(10000)) {
    std::optional<v1::ActionCommand> c = NextCommand(timeout);
    if (!c) return std::nullopt;
    return c->action().id();
  }
  // The first action `id`, dropping those before it.
  std::optional<v1::ActionCommand> WaitForAction(int id) {
    return commands_.WaitFor(
        [id](const v1::ActionCommand& c) { return c.action().id() == id; },
        milliseconds(10000));
  }
  int Count(int id) {
    std::lock_guard<std::mutex> lock(mu_);
    return static_cast<int>(std::count(all_.begin(), all_.end(), id));
  }
  // The next Stop's reason; nullopt after `timeout`.
  std::optional<std::string> NextStop(milliseconds timeout = milliseconds(10000)) {
    return stops_.WaitFor([](const std::string&) { return true; }, timeout);
  }
  // The reasons of every Stop the robot was sent, in order.
  std::vector<std::string> Stops() {
    std::lock_guard<std::mutex> lock(mu_);
    return stop_reasons_;
  }

 private:
  void Loop() {
    using Clock = std::chrono::steady_clock;
    std::vector<std::pair<uint64_t, Clock::time_point>> running;
    auto next_frame = Clock::now();
    uint64_t seq = 0;
    while (!done_) {
      auto cmd = link_.inbox.WaitFor([](const v1::RobotCommand&) { return true; },
                                     milliseconds(10));
      const auto now = Clock::now();
      if (cmd && cmd->has_action()) {
        {
          std::lock_guard<std::mutex> lock(mu_);
          all_.push_back(cmd->action().action().id());
        }
        commands_.Push(cmd->action());
        running.emplace_back(cmd->action().command_id(),
                             now + milliseconds(action_ms_.load()));
      } else if (cmd && cmd->has_stop()) {
        running.clear();  // abandoned: a stopped action never finishes
        {
          std::lock_guard<std::mutex> lock(mu_);
          stop_reasons_.push_back(cmd->stop().reason());
        }
        stops_.Push(cmd->stop().reason());
      }
      for (auto it = running.begin(); it != running.end();) {
        if (it->second <= now) {
          link_.Finished(it->first);
          it = running.erase(it);
        } else {
          ++it;
        }
      }
      if (now >= next_frame) {
        link_.Frame(0, 500, ++seq);
        next_frame = now + milliseconds(50);
      }
    }
  }

  FakeRobot link_;
  std::atomic<bool> done_{false};
  std::atomic<int> action_ms_{100};
  std::mutex mu_;
  std::vector<int> all_;                   // GUARDED_BY(mu_)
  std::vector<std::string> stop_reasons_;  // GUARDED_BY(mu_)
  Inbox<v1::ActionCommand> commands_;
  Inbox<std::string> stops_;
  std::thread thread_;
};

size_t Occurrences(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos;
       at = text.find(what, at + what.size())) {
    ++n;
  }
  return n;
}

// How often `text` shows aibod's Stopped answer for abandoning command `id`:
// "stopped (abandoned command 12)" or "stopped (abandoned command 12, ...".
size_t StoppedLines(const std::string& text, uint64_t id) {
  const std::string line = "stopped (abandoned command " + std::to_string(id);
  return Occurrences(text, line + ")") + Occurrences(text, line + ",");
}

// A virtual game controller (SDL's automatic mapping for its virtual type).
class VirtualPad {
 public:
  VirtualPad() {
    const int index =
        SDL_JoystickAttachVirtual(SDL_JOYSTICK_TYPE_GAMECONTROLLER,
                                  SDL_CONTROLLER_AXIS_MAX, SDL_CONTROLLER_BUTTON_MAX, 0);
    if (index < 0) return;
    id_ = SDL_JoystickGetDeviceInstanceID(index);
    joystick_ = SDL_JoystickOpen(index);
  }
  ~VirtualPad() { Unplug(); }
  bool ok() const { return joystick_ != nullptr; }
  void Button(int b, bool down) {
    SDL_JoystickSetVirtualButton(joystick_, b, down ? 1 : 0);
  }
  void Axis(int a, int value) {
    SDL_JoystickSetVirtualAxis(joystick_, a, static_cast<Sint16>(value));
  }
  void Unplug() {
    if (joystick_ == nullptr) return;
    SDL_JoystickClose(joystick_);
    joystick_ = nullptr;
    for (int i = 0; i < SDL_NumJoysticks(); ++i) {
      if (SDL_JoystickGetDeviceInstanceID(i) == id_) SDL_JoystickDetachVirtual(i);
    }
  }

 private:
  SDL_JoystickID id_ = -1;
  SDL_Joystick* joystick_ = nullptr;
};

// A child process on a pseudo-terminal (so keyboard mode has its terminal).
class PtyChild {
 public:
  ~PtyChild() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      Wait();
    }
    if (master_ >= 0) close(master_);
  }
  bool Start(std::vector<std::string> args) {
    args.insert(args.begin(), AIBO_JOY_BIN);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_ = forkpty(&master_, nullptr, nullptr, nullptr);
    if (pid_ == 0) {
      execv(argv[0], argv.data());
      _exit(127);
    }
    return pid_ > 0;
  }
  void Type(const std::string& bytes) {
    ASSERT_EQ(write(master_, bytes.data(), bytes.size()),
              static_cast<ssize_t>(bytes.size()));
  }
  // Reads until `text` appears (consuming through it); false after 15 s.
  bool WaitFor(const std::string& text) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    for (;;) {
      const size_t at = buf_.find(text);
      if (at != std::string::npos) {
        seen_ += buf_.substr(0, at + text.size());
        buf_.erase(0, at + text.size());
        return true;
      }
      if (ReadSome(deadline) != Read::kData) return false;
    }
  }
  // Reads until the child has closed the terminal (it exited); false after 15 s.
  bool Drain() {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    for (;;) {
      const Read r = ReadSome(deadline);
      if (r != Read::kData) return r == Read::kClosed;
    }
  }
  // Everything read so far, for failure messages.
  std::string output() const { return seen_ + buf_; }
  // The line the last match ended in, up to that match.
  std::string LastLine() const {
    const size_t start = seen_.rfind('\n');
    return seen_.substr(start == std::string::npos ? 0 : start + 1);
  }
  void Signal(int sig) { kill(pid_, sig); }
  int Wait() {
    int status = 0;
    const pid_t pid = pid_;
    pid_ = -1;
    if (pid <= 0 || waitpid(pid, &status, 0) != pid) return -1000;
    if (WIFEXITED(status)) return WEXITSTATUS(status);
    if (WIFSIGNALED(status)) return -WTERMSIG(status);
    return -1000;
  }

 private:
  enum class Read { kData, kClosed, kTimedOut };
  // Waits until `deadline` for output and appends what comes to buf_; kClosed
  // once the child's side is closed (read fails with EIO).
  Read ReadSome(std::chrono::steady_clock::time_point deadline) {
    const auto left = std::chrono::duration_cast<milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return Read::kTimedOut;
    pollfd p{master_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left.count())) <= 0) return Read::kTimedOut;
    char chunk[1024];
    const ssize_t n = read(master_, chunk, sizeof chunk);
    if (n <= 0) return Read::kClosed;
    buf_.append(chunk, static_cast<size_t>(n));
    return Read::kData;
  }

  pid_t pid_ = -1;
  int master_ = -1;
  std::string buf_, seen_;
};

// Rewards come from each taught transition too; praise is the person's.
bool Praised(const v1::Event& e) {
  return e.has_reward() && e.reward().cause().rfind("praise", 0) == 0;
}

class JoyEndToEndTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Headless: no window, no sound, for this process and the children.
    setenv("SDL_VIDEODRIVER", "dummy", 1);
    setenv("SDL_AUDIODRIVER", "dummy", 1);
  }
  void SetUp() override {
    ASSERT_TRUE(daemon_.ok());
    control_ = v1::Control::NewStub(daemon_.channel());
    robot_ = std::make_unique<StandInRobot>(daemon_.channel());
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!Status().robot_linked() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(milliseconds(20));
    }
    ASSERT_TRUE(Status().robot_linked());
    SetMode("teach");
    SDL_SetHint(SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS, "1");
    ASSERT_EQ(SDL_InitSubSystem(SDL_INIT_GAMECONTROLLER), 0) << SDL_GetError();
  }
  void TearDown() override {
    if (joy_.joinable()) StopJoy();
    SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER);
    if (SDL_WasInit(SDL_INIT_EVERYTHING) == 0) SDL_Quit();  // as aibo-joy does
    robot_.reset();
    EXPECT_EQ(daemon_.Stop(), 0);
  }

  void SetMode(const std::string& mode) {
    const grpc::Status s = SetModeOn(control_.get(), mode);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }

  v1::StatusReply Status() { return StatusOf(control_.get()); }

  // Runs the pad loop in-process; its lines go to lines_.
  void StartJoy() {
    joy::JoyOptions o;
    o.aibod = clients::Connection(daemon_.address());
    o.print = [this](const std::string& line) {
      std::fprintf(stderr, "  aibo-joy| %s\n", line.c_str());
      lines_.Push(line);
    };
    o.stop = &stop_;
    o.retry_interval = milliseconds(200);
    options_ = o;
    joy_ = std::thread([this] { result_ = joy::RunPadTeleop(options_); });
  }
  // StartJoy, then waits until the loop holds the teleop lease.
  void StartJoyWithLease() {
    StartJoy();
    ASSERT_TRUE(SawLine("holding the teleop lease"));
  }
  void StopJoy() {
    stop_ = true;
    joy_.join();
    EXPECT_TRUE(result_.ok()) << result_.ToString();
  }
  // The first line with `text` within `timeout`; drops the lines before.
  std::optional<std::string> Line(const std::string& text,
                                  milliseconds timeout = milliseconds(10000)) {
    return lines_.WaitFor(
        [&](const std::string& l) { return l.find(text) != std::string::npos; }, timeout);
  }
  bool SawLine(const std::string& text, milliseconds timeout = milliseconds(10000)) {
    return Line(text, timeout).has_value();
  }
  // The robot is sent exactly one Stop, for the teleop, and aibo-joy shows
  // aibod's answer naming the action abandoned, once. Returns that line.
  std::string StopsOnce(uint64_t abandoned, size_t stops_before) {
    EXPECT_EQ(robot_->NextStop(), kTeleopStop);
    std::optional<std::string> line = Line("stopped (");
    EXPECT_TRUE(line) << "no Stopped answer shown";
    if (!line) return "";
    EXPECT_EQ(StoppedLines(*line, abandoned), 1u) << *line;
    EXPECT_FALSE(SawLine("stopped (", milliseconds(1500))) << "a second stop";
    EXPECT_EQ(robot_->Stops().size(), stops_before + 1);
    return *line;
  }
  // Plugs in a pad and waits until the loop drives with it.
  // Holds the dead-man and pushes the stick forward: the walk the robot is
  // then sent, or nullopt when none comes.
  std::optional<v1::ActionCommand> DriveForward(VirtualPad* pad) {
    pad->Button(kDeadman, true);
    pad->Axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);
    return robot_->WaitForAction(kWalkForward);
  }

  std::unique_ptr<VirtualPad> PlugIn() {
    auto pad = std::make_unique<VirtualPad>();
    EXPECT_TRUE(pad->ok()) << SDL_GetError();
    EXPECT_TRUE(SawLine("driving with"));
    return pad;
  }
  bool PersonChose(FakeDashboard& dash, int id) {
    return dash
        .Next([id](const v1::Event& e) {
          return e.has_action() && e.action().action().id() == id &&
                 e.action().source() == v1::ACTION_SOURCE_PERSON;
        })
        .has_value();
  }

  Daemon daemon_;
  std::unique_ptr<v1::Control::Stub> control_;
  std::unique_ptr<StandInRobot> robot_;
  Inbox<std::string> lines_;
  std::atomic<bool> stop_{false};
  joy::JoyOptions options_;
  std::thread joy_;
  aibo::Status result_;
};

TEST_F(JoyEndToEndTest, TheStickDrivesWithTheDeadmanAndLettingGoStopsOnce) {
  FakeDashboard dash(daemon_.channel(), /*skip_frames=*/true);
  ASSERT_NO_FATAL_FAILURE(StartJoyWithLease());
  auto pad = PlugIn();

  // Without the dead-man the stick does nothing.
  pad->Axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);
  ASSERT_TRUE(SawLine("hold leftshoulder (the dead-man) to drive"));
  EXPECT_FALSE(robot_->NextAction(milliseconds(700)));

  // With it: walk_forward, by a person, again and again while held (2 Hz).
  pad->Button(kDeadman, true);
  ASSERT_EQ(robot_->NextAction(), kWalkForward);
  EXPECT_TRUE(PersonChose(dash, kWalkForward));
  ASSERT_EQ(robot_->NextAction(), kWalkForward) << "autorepeat";
  ASSERT_TRUE(SawLine("robot: walk_forward, chosen by you"));

  // A long step, with the next one queued behind it by the autorepeat.
  robot_->SetActionTime(kLongAction);
  std::optional<v1::ActionCommand> running = robot_->WaitForAction(kWalkForward);
  ASSERT_TRUE(running);
  ASSERT_TRUE(SawLine("(command " + std::to_string(running->command_id()) + ")"));
  ASSERT_TRUE(SawLine("queued: walk_forward"));

  // Letting go of the dead-man with the stick still pushed: one stop, which
  // abandons the step and drops the queued one, then nothing more although
  // the stick stays where it is.
  pad->Button(kDeadman, false);
  ASSERT_TRUE(SawLine("you: stop"));
  EXPECT_EQ(StopsOnce(running->command_id(), 0),
            "stopped (abandoned command " + std::to_string(running->command_id()) +
                ", dropped a queued command)");
  EXPECT_EQ(robot_->NextAction(milliseconds(500)), std::nullopt);
  pad->Axis(SDL_CONTROLLER_AXIS_LEFTY, 0);

  // The praise button praises, dead-man or not.
  pad->Button(kPraiseButton, true);
  auto reward = dash.Next(Praised);
  ASSERT_TRUE(reward);
  EXPECT_EQ(reward->reward().kind(), v1::REWARD_KIND_POSITIVE_FINAL);
  EXPECT_EQ(reward->reward().cause(), "praise: teleop");
  EXPECT_TRUE(SawLine("feedback recorded"));
  pad->Button(kPraiseButton, false);

  // The dead-man alone moves nothing; letting go of it stops once more. The
  // robot is idle, so aibod has nothing to abandon and sends it no Stop.
  pad->Button(kDeadman, true);
  EXPECT_EQ(robot_->NextAction(milliseconds(500)), std::nullopt);
  pad->Button(kDeadman, false);
  EXPECT_TRUE(SawLine("stopped (the robot was idle)"));
  EXPECT_FALSE(SawLine("stopped (", milliseconds(1500))) << "a second stop";
  EXPECT_EQ(robot_->Stops(), std::vector<std::string>{kTeleopStop});
  // A stop is Teleop's Stop, never an action.
  EXPECT_EQ(robot_->Count(kDoNothing), 0);

  StopJoy();
}

TEST_F(JoyEndToEndTest, PraiseRightAfterTheRobotEndedAnEpisodeItselfIsShownAsJudgingIt) {
  ASSERT_NO_FATAL_FAILURE(StartJoyWithLease());
  auto pad = PlugIn();
  // One step forward: the stick let go before the autorepeat sends another,
  // the dead-man once the step is done (letting go of it stops the robot).
  auto step_forward = [&](const std::string& then) {
    pad->Button(kDeadman, true);
    pad->Axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);
    ASSERT_EQ(robot_->NextAction(), kWalkForward);
    pad->Axis(SDL_CONTROLLER_AXIS_LEFTY, 0);
    ASSERT_TRUE(SawLine(then));
    pad->Button(kDeadman, false);
  };
  auto praise = [&](const std::string& then) {
    pad->Button(kPraiseButton, true);
    EXPECT_TRUE(SawLine(then));
    pad->Button(kPraiseButton, false);
  };
  step_forward("step 1 of episode");
  praise("feedback recorded");
  // The same step again reaches the praised state: the robot ends it itself.
  step_forward("the episode ended");
  praise("feedback judged the ending of episode 2, which the robot ended itself");
}

TEST_F(JoyEndToEndTest, TheStopButtonStopsAtOnce) {
  robot_->SetActionTime(kLongAction);
  ASSERT_NO_FATAL_FAILURE(StartJoyWithLease());
  auto pad = PlugIn();
  pad->Button(kDeadman, true);
  std::this_thread::sleep_for(milliseconds(100));  // held before the button
  pad->Button(SDL_CONTROLLER_BUTTON_A, true);      // sit_down
  std::optional<v1::ActionCommand> running = robot_->WaitForAction(kSitDown);
  ASSERT_TRUE(running);
  pad->Button(SDL_CONTROLLER_BUTTON_A, false);
  pad->Button(kStopButton, true);
  ASSERT_TRUE(SawLine("you: stop (button back)"));
  StopsOnce(running->command_id(), 0);
  pad->Button(kStopButton, false);
  pad->Button(kDeadman, false);
  // The dead-man let go of afterwards stops once more, the robot idle now.
  EXPECT_TRUE(SawLine("stopped (the robot was idle)"));
  EXPECT_EQ(robot_->Count(kDoNothing), 0);
  StopJoy();
}

TEST_F(JoyEndToEndTest, UnpluggingWhileDrivingStopsOnce) {
  robot_->SetActionTime(kLongAction);
  ASSERT_NO_FATAL_FAILURE(StartJoyWithLease());
  // Unplugged mid-walk, the pad stops the robot once; plugged in again, it
  // drives again, and unplugging stops again.
  for (int plugged = 0; plugged < 2; ++plugged) {
    auto pad = PlugIn();
    std::optional<v1::ActionCommand> running = DriveForward(pad.get());
    ASSERT_TRUE(running);
    pad->Unplug();
    ASSERT_TRUE(SawLine("pad unplugged"));
    StopsOnce(running->command_id(), plugged);
    if (plugged == 0) {
      EXPECT_EQ(robot_->NextAction(milliseconds(500)), std::nullopt);
    }
  }
  EXPECT_EQ(robot_->Count(kDoNothing), 0);
  StopJoy();
}

// Online: the policy drives and aibod refuses commands, but a stop still
// stops the robot; the policy acts again from the next frame.
TEST_F(JoyEndToEndTest, AStopWorksOnline) {
  robot_->SetActionTime(kLongAction);
  ASSERT_NO_FATAL_FAILURE(StartJoyWithLease());
  auto pad = PlugIn();
  SetMode("online");
  std::optional<v1::ActionCommand> policy = robot_->NextCommand();
  ASSERT_TRUE(policy);

  pad->Button(kStopButton, true);
  ASSERT_TRUE(SawLine("you: stop (button back)"));
  StopsOnce(policy->command_id(), 0);
  pad->Button(kStopButton, false);

  // The policy's next action; the stick is refused; letting go of the
  // dead-man stops that action too.
  policy = robot_->NextCommand();
  ASSERT_TRUE(policy);
  pad->Button(kDeadman, true);
  pad->Axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);
  ASSERT_TRUE(SawLine("aibod refused walk_forward: command: mode online"));
  pad->Axis(SDL_CONTROLLER_AXIS_LEFTY, 0);
  pad->Button(kDeadman, false);
  StopsOnce(policy->command_id(), 1);
  StopJoy();
}

TEST_F(JoyEndToEndTest, ASecondClientIsToldWhoHoldsTheLeaseAndTakesItWhenFree) {
  ASSERT_NO_FATAL_FAILURE(StartJoyWithLease());
  const std::string holder = Status().teleop_holder();
  ASSERT_FALSE(holder.empty());

  PtyChild second;
  ASSERT_TRUE(second.Start({"--addr", daemon_.address()}));
  ASSERT_TRUE(second.WaitFor("teleop lease is held by ")) << second.output();
  ASSERT_TRUE(second.WaitFor("trying again")) << second.output();
  EXPECT_NE(second.LastLine().find(holder), std::string::npos)
      << second.LastLine() << " should name " << holder;

  // The first one leaves (with one stop); the second takes the lease.
  StopJoy();
  EXPECT_TRUE(SawLine("stopped (the robot was idle)"));
  ASSERT_TRUE(second.WaitFor("holding the teleop lease")) << second.output();
  EXPECT_NE(Status().teleop_holder(), holder);

  // It leaves on SIGTERM with one stop of its own, while it holds the lease.
  second.Signal(SIGTERM);
  EXPECT_TRUE(second.Drain()) << second.output();
  EXPECT_EQ(second.Wait(), 0) << second.output();
  EXPECT_EQ(Occurrences(second.output(), "stopped (the robot was idle)"), 1u)
      << second.output();
  EXPECT_TRUE(robot_->Stops().empty()) << "the robot was idle throughout";
}

TEST_F(JoyEndToEndTest, KeyboardModeOnATerminal) {
  FakeDashboard dash(daemon_.channel(), /*skip_frames=*/true);
  PtyChild joy;
  ASSERT_TRUE(joy.Start({"--keyboard", "--addr", daemon_.address()}));
  ASSERT_TRUE(joy.WaitFor("w walk_forward")) << joy.output();  // the keys, on screen
  ASSERT_TRUE(joy.WaitFor("holding the teleop lease")) << joy.output();

  joy.Type("w");
  ASSERT_TRUE(joy.WaitFor("you: walk_forward (key w)")) << joy.output();
  ASSERT_EQ(robot_->NextAction(), kWalkForward);
  EXPECT_TRUE(PersonChose(dash, kWalkForward));
  ASSERT_TRUE(joy.WaitFor("step ")) << joy.output();

  joy.Type("y");
  ASSERT_TRUE(joy.WaitFor("key y does nothing")) << joy.output();

  joy.Type("p");
  auto reward = dash.Next(Praised);
  ASSERT_TRUE(reward);
  EXPECT_EQ(reward->reward().cause(), "praise: teleop");
  ASSERT_TRUE(joy.WaitFor("feedback recorded")) << joy.output();
  // Praise ended the episode; the next one has its state from the next frame.
  std::this_thread::sleep_for(milliseconds(200));

  // Space stops the robot in the middle of a long action.
  robot_->SetActionTime(kLongAction);
  joy.Type("1");
  std::optional<v1::ActionCommand> running = robot_->WaitForAction(kSitDown);
  ASSERT_TRUE(running);
  joy.Type(" ");
  ASSERT_TRUE(joy.WaitFor("you: stop (key space)")) << joy.output();
  EXPECT_EQ(robot_->NextStop(), kTeleopStop);
  ASSERT_TRUE(joy.WaitFor("stopped (abandoned command " +
                          std::to_string(running->command_id()) + ")"))
      << joy.output();
  std::this_thread::sleep_for(milliseconds(200));  // the state from the next frame

  // Escape quits, after one stop.
  joy.Type("w");
  running = robot_->WaitForAction(kWalkForward);
  ASSERT_TRUE(running);
  joy.Type("\x1b");
  EXPECT_EQ(robot_->NextStop(), kTeleopStop);
  EXPECT_TRUE(joy.Drain()) << joy.output();
  EXPECT_EQ(joy.Wait(), 0) << joy.output();
  EXPECT_EQ(StoppedLines(joy.output(), running->command_id()), 1u) << joy.output();
  EXPECT_EQ(Occurrences(joy.output(), "stopped ("), 2u) << joy.output();
  EXPECT_EQ(robot_->Stops(), (std::vector<std::string>{kTeleopStop, kTeleopStop}));
  EXPECT_EQ(robot_->Count(kDoNothing), 0);
}

// A key pressed right after praise, before the next episode has its first
// frame, waits for that frame in aibod and runs there; it used to be refused
// ("no sensor frame yet in this episode").
TEST_F(JoyEndToEndTest, AKeyRightAfterPraiseRunsAtTheNextEpisodesFirstFrame) {
  PtyChild joy;
  ASSERT_TRUE(joy.Start({"--keyboard", "--addr", daemon_.address()}));
  ASSERT_TRUE(joy.WaitFor("holding the teleop lease")) << joy.output();
  joy.Type("w");
  ASSERT_EQ(robot_->NextAction(), kWalkForward);
  ASSERT_TRUE(joy.WaitFor("step ")) << joy.output();

  joy.Type("p1");  // praise and sit_down at once, as a quick hand does
  ASSERT_TRUE(joy.WaitFor("feedback recorded")) << joy.output();
  EXPECT_EQ(robot_->NextAction(), kSitDown) << joy.output();
  ASSERT_TRUE(joy.WaitFor("robot: sit_down, chosen by you")) << joy.output();
  EXPECT_EQ(Occurrences(joy.output(), "aibod refused"), 0u) << joy.output();

  joy.Type("\x1b");
  EXPECT_TRUE(joy.Drain()) << joy.output();
  EXPECT_EQ(joy.Wait(), 0) << joy.output();
}

// Ctrl-C on the terminal and SIGTERM: one stop, then a clean exit.
class JoyLeavingTest : public JoyEndToEndTest,
                       public ::testing::WithParamInterface<const char*> {};

TEST_P(JoyLeavingTest, StopsTheRobotOnceAndExitsCleanly) {
  robot_->SetActionTime(kLongAction);
  PtyChild joy;
  ASSERT_TRUE(joy.Start({"--keyboard", "--addr", daemon_.address()}));
  ASSERT_TRUE(joy.WaitFor("holding the teleop lease")) << joy.output();
  joy.Type("1");
  std::optional<v1::ActionCommand> running = robot_->WaitForAction(kSitDown);
  ASSERT_TRUE(running);
  if (std::string(GetParam()) == "ctrl-c") {
    joy.Type("\x03");  // the terminal's interrupt character: SIGINT
  } else {
    joy.Signal(SIGTERM);
  }
  EXPECT_EQ(robot_->NextStop(), kTeleopStop);
  EXPECT_TRUE(joy.Drain()) << joy.output();
  EXPECT_EQ(joy.Wait(), 0) << joy.output();
  EXPECT_EQ(Occurrences(joy.output(), "stopped ("), 1u) << joy.output();
  EXPECT_EQ(StoppedLines(joy.output(), running->command_id()), 1u) << joy.output();
  EXPECT_EQ(robot_->Stops(), std::vector<std::string>{kTeleopStop});
  EXPECT_EQ(robot_->Count(kDoNothing), 0);
}

INSTANTIATE_TEST_SUITE_P(CtrlCAndSigterm, JoyLeavingTest,
                         ::testing::Values("ctrl-c", "sigterm"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           return std::string(
                               info.param == std::string("ctrl-c") ? "CtrlC" : "Sigterm");
                         });

// A temporary directory with files in it, removed at the end.
class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/aibo-joy-test-XXXXXX";
    path_ = mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string p = path_ + "/" + name;
    std::ofstream(p) << text;
    chmod(p.c_str(), 0600);  // aibod refuses a world-readable token file
    return p;
  }

 private:
  std::string path_;
};

// Runs the pad loop with `token` until it holds the lease or gives up;
// returns its status and what it printed.
std::pair<aibo::Status, std::string> DriveWithToken(const Daemon& daemon,
                                                    const std::string& token) {
  Inbox<std::string> lines;
  std::atomic<bool> stop{false};
  joy::JoyOptions o;
  o.aibod = clients::Connection(daemon.address(), token);
  o.print = [&lines](const std::string& l) { lines.Push(l); };
  o.stop = &stop;
  aibo::Status result;
  std::atomic<bool> ended{false};
  std::thread loop([&] {
    result = joy::RunPadTeleop(o);
    ended = true;
  });
  std::string said;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!ended && !stop && std::chrono::steady_clock::now() < deadline) {
    auto l = lines.WaitFor([](const std::string&) { return true; }, milliseconds(100));
    if (!l) continue;
    said += *l + "\n";
    if (l->find("holding the teleop lease") != std::string::npos) stop = true;
  }
  stop = true;
  loop.join();
  return {result, said};
}

// aibod goes away and comes back on the same address (a restart): the session
// says it lost the lease, keeps trying, and holds it again once aibod serves.
TEST(JoyReconnectTest, TakesTheLeaseAgainWhenAibodComesBack) {
  auto first = std::make_unique<Daemon>();
  ASSERT_TRUE(first->ok());
  const int port = first->port();
  Inbox<std::string> lines;
  joy::TeleopSessionOptions o;
  o.aibod = clients::Connection(first->address());
  o.retry_interval = milliseconds(200);
  o.print = [&](const std::string& line) {
    std::fprintf(stderr, "  aibo-joy| %s\n", line.c_str());
    lines.Push(line);
  };
  joy::TeleopSession session(o);
  session.Start();
  // As the input loop does, so the lease does not lapse meanwhile.
  std::atomic<bool> done{false};
  std::thread keep_alive([&] {
    while (!done) {
      session.KeepAlive();
      std::this_thread::sleep_for(milliseconds(20));
    }
  });
  auto saw = [&](const std::string& text, milliseconds timeout) {
    return lines
        .WaitFor([&](const std::string& l) { return l.find(text) != std::string::npos; },
                 timeout)
        .has_value();
  };
  ASSERT_TRUE(saw("holding the teleop lease", milliseconds(10000)));
  EXPECT_EQ(first->Stop(), 0);
  first.reset();
  ASSERT_TRUE(saw("is unavailable", milliseconds(10000)));
  EXPECT_FALSE(session.holding());
  std::this_thread::sleep_for(std::chrono::seconds(3));

  DaemonOptions back;
  back.listen = "127.0.0.1:" + std::to_string(port);
  Daemon second(back);
  ASSERT_TRUE(second.ok());
  ASSERT_TRUE(saw("holding the teleop lease", milliseconds(10000)));
  EXPECT_TRUE(session.holding());
  EXPECT_TRUE(session.fatal().ok()) << session.fatal().ToString();
  EXPECT_FALSE(saw("lost the teleop lease", milliseconds(1000)));
  done = true;
  keep_alive.join();
  session.Close(/*stop=*/false);
}

TEST(JoyTokenTest, AnOperatorTokenDrivesAndOthersAreToldWhatToPass) {
  TempDir dir;
  DaemonOptions options;
  options.extra_args = {"--token-file",
                        dir.Write("tokens",
                                  "viewer view-token-0123456789abcdef\n"
                                  "operator op-token-0123456789abcdef\n")};
  Daemon daemon(options);
  ASSERT_TRUE(daemon.ok());

  auto [op, op_said] = DriveWithToken(daemon, "op-token-0123456789abcdef");
  EXPECT_TRUE(op.ok()) << op.ToString();
  EXPECT_NE(op_said.find("holding the teleop lease"), std::string::npos) << op_said;

  auto [viewer, viewer_said] = DriveWithToken(daemon, "view-token-0123456789abcdef");
  EXPECT_EQ(viewer.code(), StatusCode::kPermissionDenied) << viewer.ToString();
  EXPECT_NE(viewer.message().find("--token-file"), std::string::npos);

  auto [none, none_said] = DriveWithToken(daemon, "");
  EXPECT_EQ(none.code(), StatusCode::kUnauthenticated) << none.ToString();
  EXPECT_EQ(daemon.Stop(), 0);
}

// A mapping file from before Teleop had Stop is refused by the binary, naming
// the field, before it connects.
TEST(JoyOldMappingTest, TheBinaryRefusesStopAction) {
  TempDir dir;
  const std::string path =
      dir.Write("old.toml", "deadzone = 0.3\nstop_action = \"do_nothing\"\n");
  PtyChild joy;
  ASSERT_TRUE(joy.Start({"--keyboard", "--config", path, "--addr", "127.0.0.1:1"}));
  EXPECT_TRUE(joy.Drain()) << joy.output();
  EXPECT_EQ(joy.Wait(), 2) << joy.output();
  EXPECT_NE(joy.output().find(path + ":2: stop_action: is no longer a field"),
            std::string::npos)
      << joy.output();
  EXPECT_NE(joy.output().find("Teleop Stop"), std::string::npos) << joy.output();
}

TEST(JoyTokenTest, TokenFiles) {
  TempDir dir;
  EXPECT_EQ(*clients::ReadTokenFile(dir.Write("bare", "# mine\n\n  tok-1  \n")), "tok-1");
  EXPECT_EQ(*clients::ReadTokenFile(dir.Write("role", "operator tok-2\n")), "tok-2");
  StatusOr<std::string> empty = clients::ReadTokenFile(dir.Write("empty", "# none\n"));
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), StatusCode::kInvalidArgument);
  StatusOr<std::string> missing = clients::ReadTokenFile("/nonexistent/token");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("--token-file"), std::string::npos);
}

}  // namespace
}  // namespace aibo::testing
