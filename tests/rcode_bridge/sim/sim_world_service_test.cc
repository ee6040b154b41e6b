// The SimWorld gRPC control service over a real loopback channel, with the
// R-CODE server on the same SimControl to check what the robot then senses.
#include "rcode_bridge/sim/sim_world_service.h"

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <string>
#include <vector>

#include "aibo/v1/sim.grpc.pb.h"
#include "rcode_bridge/sim/rcode_server.h"
#include "rcode_bridge/sim/sim_world_server.h"
#include "tests/rcode_bridge/sim/quiet_sim.h"
#include "tests/rcode_bridge/sim/rcode_test_client.h"

namespace aibo::sim {
namespace {

namespace v1 = aibo::v1;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

class SimWorldServiceTest : public aibo::testing::QuietSimTest {
 protected:
  void SetUp() override {
    QuietSimTest::SetUp();
    if (HasFatalFailure()) return;
    auto listen = ParseControlListen("127.0.0.1:0");
    ASSERT_TRUE(listen.ok()) << listen.status().ToString();
    auto server = SimWorldServer::Start(control_.get(), *listen);
    ASSERT_TRUE(server.ok()) << server.status().ToString();
    server_ = std::move(*server);
    ASSERT_NE(server_->port(), 0);
    EXPECT_EQ(server_->address(), "127.0.0.1:" + std::to_string(server_->port()));
    stub_ = v1::SimWorld::NewStub(
        grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials()));
  }

  // A fresh context with a deadline, so a broken server fails instead of hanging.
  static std::unique_ptr<grpc::ClientContext> Ctx() {
    auto c = std::make_unique<grpc::ClientContext>();
    c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    return c;
  }

  v1::GroundTruth Truth() {
    v1::GroundTruth t;
    const grpc::Status s =
        stub_->GetGroundTruth(Ctx().get(), v1::GroundTruthRequest{}, &t);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return t;
  }

  grpc::Status Say(const v1::SayRequest& r) {
    v1::SimReply reply;
    return stub_->Say(Ctx().get(), r, &reply);
  }
  grpc::Status Touch(const v1::TouchRequest& r) {
    v1::SimReply reply;
    return stub_->Touch(Ctx().get(), r, &reply);
  }
  grpc::Status PlaceBall(double x_m, double y_m, double vx = 0, double vy = 0) {
    v1::PlaceBallRequest r;
    r.mutable_position()->set_x_m(x_m);
    r.mutable_position()->set_y_m(y_m);
    r.mutable_velocity()->set_x_m(vx);
    r.mutable_velocity()->set_y_m(vy);
    v1::SimReply reply;
    return stub_->PlaceBall(Ctx().get(), r, &reply);
  }
  grpc::Status SetNoise(double sensor, double motion, double voice) {
    v1::SetNoiseRequest r;
    r.set_sensor_noise(sensor);
    r.set_motion_noise(motion);
    r.set_voice_error_rate(voice);
    v1::SimReply reply;
    return stub_->SetNoise(Ctx().get(), r, &reply);
  }

  std::unique_ptr<SimWorldServer> server_;
  std::unique_ptr<v1::SimWorld::Stub> stub_;
};

// An INVALID_ARGUMENT whose message starts with "field:".
::testing::AssertionResult InvalidField(const grpc::Status& s, const std::string& field) {
  if (s.error_code() != grpc::StatusCode::INVALID_ARGUMENT) {
    return ::testing::AssertionFailure()
           << "code " << s.error_code() << " (" << s.error_message() << ")";
  }
  if (!s.error_message().starts_with(field + ":")) {
    return ::testing::AssertionFailure()
           << "message '" << s.error_message() << "' does not name " << field;
  }
  return ::testing::AssertionSuccess();
}

TEST(ParseControlListenTest, AcceptsLoopbackOnly) {
  for (const char* ok :
       {"127.0.0.1:0", "127.0.0.1:21003", "localhost:5", "[::1]:7", "127.1.2.3:65535"}) {
    EXPECT_TRUE(ParseControlListen(ok).ok()) << ok;
  }
  const auto l = ParseControlListen("127.0.0.1:21003");
  ASSERT_TRUE(l.ok());
  EXPECT_EQ(l->host, "127.0.0.1");
  EXPECT_EQ(l->port, 21003);
  for (const char* remote :
       {"0.0.0.0:21003", "192.168.1.4:1", "[::]:1", "example.com:1", "128.0.0.1:1"}) {
    const auto s = ParseControlListen(remote);
    ASSERT_FALSE(s.ok()) << remote;
    EXPECT_EQ(s.status().code(), StatusCode::kPermissionDenied) << remote;
    EXPECT_NE(s.status().message().find("loopback"), std::string::npos);
  }
  for (const char* bad : {"127.0.0.1", "127.0.0.1:", "127.0.0.1:70000", ":1",
                          "127.0.0.1:x", "127.0.0.1:-1"}) {
    const auto s = ParseControlListen(bad);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument) << bad;
  }
}

TEST(VoiceIdForPhraseTest, KnownPhrasesIgnoringCaseAndBlanks) {
  EXPECT_EQ(VoiceIdForPhrase("Good AIBO!"), 20);
  EXPECT_EQ(VoiceIdForPhrase("  go ahead! "), 37);
  EXPECT_EQ(VoiceIdForPhrase("Don't do that!"), 22);
  EXPECT_EQ(VoiceIdForPhrase("Sit down"), std::nullopt);
}

TEST_F(SimWorldServiceTest, SayLatchesAuVoiceWithTheId) {
  v1::SayRequest r;
  r.set_voice_id(37);
  ASSERT_TRUE(Say(r).ok());
  auto c = Connected();
  EXPECT_EQ(c->Query("PRINT:\"%d %d\":AU_Voice:AU_Voice_ID"), "1 37");
  EXPECT_EQ(c->Command("CLR:SENSORS"), "");
  r.set_phrase("Good AIBO!");
  ASSERT_TRUE(Say(r).ok());
  EXPECT_EQ(c->Query("PRINT:\"%d %d\":AU_Voice:AU_Voice_ID"), "1 20");
}

TEST_F(SimWorldServiceTest, TouchHeadLatchesHeadPatAndBackLatchesBackOn) {
  v1::TouchRequest r;
  r.set_where(v1::TouchRequest::WHERE_HEAD);
  r.set_duration_s(0.5);
  ASSERT_TRUE(Touch(r).ok());
  auto c = Connected();
  EXPECT_EQ(c->Query("PRINT:\"%d %d\":Head_Pat:Back_ON"), "1 0");
  r.set_where(v1::TouchRequest::WHERE_BACK);
  ASSERT_TRUE(Touch(r).ok());
  EXPECT_EQ(c->Query("GET:Back_ON"), "1");
}

TEST_F(SimWorldServiceTest, PlaceBallAheadIsSeenAndRemoveBallTakesItAway) {
  // The robot starts at (0.75, 0.25) m facing the back wall (+y).
  ASSERT_TRUE(PlaceBall(0.75, 0.8).ok());
  const v1::GroundTruth t = Truth();
  EXPECT_TRUE(t.ball_present());
  EXPECT_TRUE(t.ball_visible());
  EXPECT_DOUBLE_EQ(t.ball().x_m(), 0.75);
  EXPECT_DOUBLE_EQ(t.ball().y_m(), 0.8);
  auto c = Connected();
  EXPECT_EQ(c->Query("GET:Pink_Ball"), "1");

  v1::SimReply reply;
  ASSERT_TRUE(stub_->RemoveBall(Ctx().get(), v1::RemoveBallRequest{}, &reply).ok());
  const v1::GroundTruth gone = Truth();
  EXPECT_FALSE(gone.ball_present());
  EXPECT_FALSE(gone.ball_visible());
}

TEST_F(SimWorldServiceTest, GroundTruthIsInMetresAndRadians) {
  const v1::GroundTruth t = Truth();
  EXPECT_DOUBLE_EQ(t.pose().x_m(), 0.75);
  EXPECT_DOUBLE_EQ(t.pose().y_m(), 0.25);
  EXPECT_NEAR(t.pose().heading_rad(), std::numbers::pi / 2, 1e-12);
  EXPECT_EQ(t.posture(), "standing");
  EXPECT_TRUE(t.ball_present());  // the default ball at (1.1, 1.15) m
  EXPECT_DOUBLE_EQ(t.ball().x_m(), 1.1);
  EXPECT_DOUBLE_EQ(t.ball().y_m(), 1.15);
}

TEST_F(SimWorldServiceTest, ResetRestoresThePoseAndOptionallyTheBall) {
  auto c = Connected();
  EXPECT_EQ(c->Command("PLAY:ACTION:WALK:0:200"), "");
  EXPECT_EQ(Truth().running_action(), "walk");  // max speed: done at the next read
  EXPECT_EQ(c->Query("GET:Wait"), "0");
  const v1::GroundTruth walked = Truth();
  EXPECT_NEAR(walked.pose().y_m(), 0.45, 1e-9);
  EXPECT_EQ(walked.running_action(), "");
  ASSERT_TRUE(PlaceBall(0.3, 0.3).ok());

  v1::ResetRequest r;
  r.set_keep_ball(true);
  v1::SimReply reply;
  ASSERT_TRUE(stub_->Reset(Ctx().get(), r, &reply).ok());
  v1::GroundTruth t = Truth();
  EXPECT_DOUBLE_EQ(t.pose().x_m(), 0.75);
  EXPECT_DOUBLE_EQ(t.pose().y_m(), 0.25);
  EXPECT_NEAR(t.pose().heading_rad(), std::numbers::pi / 2, 1e-12);
  EXPECT_DOUBLE_EQ(t.ball().x_m(), 0.3);  // kept

  r.set_keep_ball(false);
  ASSERT_TRUE(stub_->Reset(Ctx().get(), r, &reply).ok());
  t = Truth();
  EXPECT_DOUBLE_EQ(t.ball().x_m(), 1.1);  // back where it started
  EXPECT_GT(reply.sim_time_s(), 0.0);

  r.set_seed(9);
  const grpc::Status s = stub_->Reset(Ctx().get(), r, &reply);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNIMPLEMENTED);
  EXPECT_TRUE(s.error_message().starts_with("seed:")) << s.error_message();
}

TEST_F(SimWorldServiceTest, SetNoiseScalesTheDefaultLevels) {
  ASSERT_TRUE(SetNoise(1.0, 0.0, 0.0).ok());
  const NoiseOptions n = control_->WithWorld([](World& w) { return w.noise(); });
  EXPECT_DOUBLE_EQ(n.distance_sigma_mm, NoiseOptions{}.distance_sigma_mm);
  EXPECT_DOUBLE_EQ(n.walk_slip_sigma, 0.0);
  ASSERT_TRUE(SetNoise(0.0, 0.5, 0.0).ok());
  const NoiseOptions m = control_->WithWorld([](World& w) { return w.noise(); });
  EXPECT_DOUBLE_EQ(m.distance_sigma_mm, 0.0);
  EXPECT_DOUBLE_EQ(m.walk_slip_sigma, NoiseOptions{}.walk_slip_sigma * 0.5);

  EXPECT_TRUE(InvalidField(SetNoise(-0.1, 0, 0), "sensor_noise"));
  EXPECT_TRUE(InvalidField(SetNoise(kNaN, 0, 0), "sensor_noise"));
  EXPECT_TRUE(InvalidField(SetNoise(0, kInf, 0), "motion_noise"));
  EXPECT_TRUE(InvalidField(SetNoise(0, 0, -1), "voice_error_rate"));
  EXPECT_TRUE(InvalidField(SetNoise(0, 0, 1.5), "voice_error_rate"));
  EXPECT_EQ(SetNoise(0, 0, 0.1).error_code(), grpc::StatusCode::UNIMPLEMENTED);
  // A refused request changes nothing.
  const NoiseOptions after = control_->WithWorld([](World& w) { return w.noise(); });
  EXPECT_DOUBLE_EQ(after.walk_slip_sigma, m.walk_slip_sigma);
}

TEST_F(SimWorldServiceTest, BadInputIsInvalidArgumentNamingTheField) {
  v1::SayRequest say;
  EXPECT_TRUE(InvalidField(Say(say), "what"));
  say.set_voice_id(70);
  EXPECT_TRUE(InvalidField(Say(say), "voice_id"));
  say.set_voice_id(-1);
  EXPECT_TRUE(InvalidField(Say(say), "voice_id"));
  say.set_phrase("Bad dog");
  EXPECT_TRUE(InvalidField(Say(say), "phrase"));

  v1::TouchRequest touch;
  EXPECT_TRUE(InvalidField(Touch(touch), "where"));  // WHERE_UNSPECIFIED
  touch.set_where(static_cast<v1::TouchRequest::Where>(42));
  EXPECT_TRUE(InvalidField(Touch(touch), "where"));
  touch.set_where(v1::TouchRequest::WHERE_HEAD);
  touch.set_duration_s(kNaN);
  EXPECT_TRUE(InvalidField(Touch(touch), "duration_s"));
  touch.set_duration_s(-1);
  EXPECT_TRUE(InvalidField(Touch(touch), "duration_s"));
  touch.set_duration_s(0);
  touch.set_where(v1::TouchRequest::WHERE_CHIN);
  EXPECT_EQ(Touch(touch).error_code(), grpc::StatusCode::UNIMPLEMENTED);

  EXPECT_TRUE(InvalidField(PlaceBall(kNaN, 0.5), "position.x_m"));
  EXPECT_TRUE(InvalidField(PlaceBall(0.5, kInf), "position.y_m"));
  EXPECT_TRUE(InvalidField(PlaceBall(-0.01, 0.5), "position.x_m"));
  EXPECT_TRUE(InvalidField(PlaceBall(0.5, 1.51), "position.y_m"));
  EXPECT_TRUE(InvalidField(PlaceBall(1.6, 0.5), "position.x_m"));
  EXPECT_TRUE(InvalidField(PlaceBall(0.5, 0.5, kNaN, 0), "velocity.x_m"));
  EXPECT_EQ(PlaceBall(0.5, 0.5, 0.1, 0).error_code(), grpc::StatusCode::UNIMPLEMENTED);
  v1::SimReply reply;
  EXPECT_TRUE(InvalidField(stub_->PlaceBall(Ctx().get(), v1::PlaceBallRequest{}, &reply),
                           "position"));

  // None of that reached the world.
  const v1::GroundTruth t = Truth();
  EXPECT_DOUBLE_EQ(t.ball().x_m(), 1.1);
  auto c = Connected();
  EXPECT_EQ(c->Query("PRINT:\"%d %d\":AU_Voice:Head_Pat"), "0 0");
}

// What a scripted person does at max speed: the robot's action is held until
// the person has looked at the world and allows it.
TEST_F(SimWorldServiceTest, LockstepHoldsTheRobotsActionUntilReleased) {
  auto lockstep = [&](bool enabled, bool release) {
    v1::LockstepRequest r;
    r.set_enabled(enabled);
    r.set_release(release);
    v1::LockstepReply reply;
    const grpc::Status s = stub_->Lockstep(Ctx().get(), r, &reply);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return reply;
  };
  EXPECT_TRUE(lockstep(true, false).enabled());
  auto c = Connected();
  EXPECT_EQ(c->Command("PLAY:ACTION:SIT"), "");
  EXPECT_EQ(c->Query("GET:Wait"), "1");
  EXPECT_EQ(c->Query("GET:Wait"), "1");
  v1::GroundTruth held = Truth();
  EXPECT_TRUE(held.action_held());
  EXPECT_EQ(held.posture(), "standing");
  EXPECT_EQ(held.running_action(), "sit");

  const v1::LockstepReply released = lockstep(true, true);
  EXPECT_TRUE(released.released());
  EXPECT_FALSE(released.action_held());
  EXPECT_DOUBLE_EQ(released.sim_time_s(), held.sim_time_s());
  EXPECT_EQ(c->Query("GET:Wait"), "0");
  const v1::GroundTruth done = Truth();
  EXPECT_FALSE(done.action_held());
  EXPECT_EQ(done.posture(), "sitting");
  EXPECT_GT(done.sim_time_s(), held.sim_time_s());
  EXPECT_EQ(lockstep(true, false).completions(), 1u);

  EXPECT_FALSE(lockstep(false, false).enabled());
  EXPECT_EQ(c->Command("PLAY:ACTION:STAND"), "");
  EXPECT_EQ(c->Query("GET:Wait"), "0");
}

TEST(SimWorldServiceLockstepTest, RefusedUnlessAtMaxSpeed) {
  SimControl control(WorldOptions{}, SimControlOptions{.speed = 10.0});
  auto listen = ParseControlListen("127.0.0.1:0");
  ASSERT_TRUE(listen.ok());
  auto server = SimWorldServer::Start(&control, *listen);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  auto stub = v1::SimWorld::NewStub(
      grpc::CreateChannel((*server)->address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::LockstepRequest r;
  r.set_enabled(true);
  v1::LockstepReply reply;
  const grpc::Status s = stub->Lockstep(&ctx, r, &reply);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(s.error_message(),
            "lockstep needs max speed (aibo-sim --speed max); this one runs at speed 10");
}

TEST_F(SimWorldServiceTest, HealthServiceAnswersServing) {
  auto channel =
      grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  // grpc.health.v1.HealthCheckRequest{} (the whole server) serialises to nothing.
  grpc::Slice empty(std::string{});
  grpc::ByteBuffer request(&empty, 1), response;
  grpc::GenericStub generic(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  grpc::Status status;
  generic.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request,
                    &response, [&](grpc::Status s) {
                      std::lock_guard lock(mu);
                      status = std::move(s);
                      done = true;
                      cv.notify_one();
                    });
  std::unique_lock lock(mu);
  cv.wait(lock, [&] { return done; });
  ASSERT_TRUE(status.ok()) << status.error_message();
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(response.Dump(&slices).ok());
  std::string bytes;
  for (const grpc::Slice& s : slices) {
    bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  EXPECT_EQ(bytes, std::string("\x08\x01", 2));  // status: SERVING
}

}  // namespace
}  // namespace aibo::sim
