#include "server/services.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "aibo/v1/robot_link.grpc.pb.h"
#include "aibo/v1/teleop.grpc.pb.h"
#include "learning/thesis_settings.h"
#include "server/brain.h"
#include "server/event_hub.h"
#include "server/metrics.h"
#include "server/security.h"

namespace aibo::server {
namespace {

namespace v1 = aibo::v1;

// The aibo.v1 services over a brain (unrecorded driver) on its own thread,
// called through an in-process channel, with a token per role.
class ServerServicesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    StatusOr<TokenAuth> auth = TokenAuth::Parse(
        "viewer viewerobot-token-01234567-0123456\noperator "
        "operatorobot-token-01234567-0123\nrobot robot-token-01234567\n");
    ASSERT_TRUE(auth.ok()) << auth.status().ToString();
    auth_ = std::move(*auth);
    BrainOptions o;
    o.learner = learning::BehaviourSequenceConfig();
    o.events = &hub_;
    o.metrics = &metrics_;
    StatusOr<std::unique_ptr<Brain>> brain = Brain::Create(io_, std::move(o));
    ASSERT_TRUE(brain.ok()) << brain.status().ToString();
    brain_ = std::move(*brain);
    io_thread_ = std::thread([this] { io_.run(); });

    services_ = MakeServices(ServiceDeps{brain_.get(), &hub_, &auth_, &metrics_, {}});
    grpc::ServerBuilder builder;
    for (const auto& s : services_) builder.RegisterService(s.get());
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    channel_ = server_->InProcessChannel(grpc::ChannelArguments());
    control_ = v1::Control::NewStub(channel_);
    policy_ = v1::Policy::NewStub(channel_);
  }
  void TearDown() override {
    if (server_ != nullptr) server_->Shutdown(std::chrono::system_clock::now());
    work_.reset();
    io_.stop();
    if (io_thread_.joinable()) io_thread_.join();
  }
  static std::unique_ptr<grpc::ClientContext> As(const std::string& token) {
    auto ctx = std::make_unique<grpc::ClientContext>();
    if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    return ctx;
  }
  grpc::Status SetMode(const std::string& token, const std::string& mode,
                       v1::ModeReply* reply) {
    v1::SetModeRequest req;
    req.set_mode(mode);
    return control_->SetMode(As(token).get(), req, reply);
  }

  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work_ =
      boost::asio::make_work_guard(io_);
  EventHub hub_{100};
  Metrics metrics_;
  TokenAuth auth_;
  std::unique_ptr<Brain> brain_;
  std::thread io_thread_;
  std::vector<std::unique_ptr<grpc::Service>> services_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Control::Stub> control_;
  std::unique_ptr<v1::Policy::Stub> policy_;
};

TEST_F(ServerServicesTest, EachCallChecksTheRoleItNeeds) {
  v1::StatusReply status;
  EXPECT_TRUE(
      control_->GetStatus(As("viewerobot-token-01234567-0123456").get(), {}, &status)
          .ok());
  EXPECT_EQ(status.mode(), "idle");

  grpc::Status none = control_->GetStatus(As("").get(), {}, &status);
  EXPECT_EQ(none.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(none.error_message(), "authorization: missing 'Bearer <token>' metadata");
  grpc::Status unknown = control_->GetStatus(As("nope").get(), {}, &status);
  EXPECT_EQ(unknown.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(unknown.error_message(), "authorization: unknown token");

  v1::ModeReply mode;
  grpc::Status viewer = SetMode("viewerobot-token-01234567-0123456", "teach", &mode);
  EXPECT_EQ(viewer.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(viewer.error_message(),
            "authorization: this call needs the operator role, the token has viewer");
  grpc::Status robot = control_->GetStatus(As("robot-token-01234567").get(), {}, &status);
  EXPECT_EQ(robot.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(brain_->mode(), Mode::kIdle);
}

TEST_F(ServerServicesTest, StreamingCallsOfTheWrongRoleAreRefusedAtOnce) {
  auto link = v1::RobotLink::NewStub(channel_);
  auto ctx = As("operatorobot-token-01234567-0123");
  auto stream = link->Connect(ctx.get());
  grpc::Status s = stream->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(s.error_message(),
            "authorization: this call needs the robot role, the token has operator");

  auto teleop = v1::Teleop::NewStub(channel_);
  auto tctx = As("robot-token-01234567");
  auto drive = teleop->Drive(tctx.get());
  s = drive->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(s.error_message(),
            "authorization: this call needs the operator role, the token has robot");
}

TEST_F(ServerServicesTest, AModeChangeIsAnsweredFromTheBrain) {
  v1::ModeReply reply;
  ASSERT_TRUE(SetMode("operatorobot-token-01234567-0123", "teach", &reply).ok());
  EXPECT_EQ(reply.mode(), "teach");
  EXPECT_EQ(reply.previous(), "idle");
  v1::ModeReply got;
  ASSERT_TRUE(
      control_->GetMode(As("viewerobot-token-01234567-0123456").get(), {}, &got).ok());
  EXPECT_EQ(got.mode(), "teach");
}

TEST_F(ServerServicesTest, TheBrainsErrorsKeepTheirCodesAndMessages) {
  v1::ModeReply mode;
  grpc::Status bogus = SetMode("operatorobot-token-01234567-0123", "bogus", &mode);
  EXPECT_EQ(bogus.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(bogus.error_message(),
            "mode: unknown mode 'bogus' (expected idle, teach, online, combined or "
            "offline)");
  grpc::Status no_robot = SetMode("operatorobot-token-01234567-0123", "online", &mode);
  EXPECT_EQ(no_robot.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(no_robot.error_message(),
            "mode: online needs a robot link and none is connected");

  v1::DeleteRewardEntryRequest del;
  del.set_id(42);
  v1::DeleteRewardEntryReply deleted;
  grpc::Status missing = policy_->DeleteRewardEntry(
      As("operatorobot-token-01234567-0123").get(), del, &deleted);
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(missing.error_message().rfind("id: ", 0), 0u) << missing.error_message();

  v1::GetEpisodeRequest get;
  get.set_id(3);
  v1::Episode episode;
  grpc::Status no_store =
      policy_->GetEpisode(As("viewerobot-token-01234567-0123456").get(), get, &episode);
  EXPECT_EQ(no_store.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(no_store.error_message(),
            "id: episode 3: episodes are kept by the experience store, and this aibod "
            "has none (set state_dir in the config file)");

  v1::SetParamsRequest params;
  params.mutable_params()->set_alpha(2.0);
  v1::LearnerParams got;
  grpc::Status alpha =
      control_->SetParams(As("operatorobot-token-01234567-0123").get(), params, &got);
  EXPECT_EQ(alpha.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(alpha.error_message().rfind("params: ", 0), 0u) << alpha.error_message();

  auto ctx = As("operatorobot-token-01234567-0123");
  auto reader = control_->Export(ctx.get(), {});
  v1::ExportChunk chunk;
  EXPECT_FALSE(reader->Read(&chunk));
  grpc::Status no_export = reader->Finish();
  EXPECT_EQ(no_export.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(no_export.error_message(),
            "export: this aibod keeps no experience store (set state_dir in the config "
            "file)");

  v1::ListAmbiguitiesReply ambiguities;
  grpc::Status no_log = policy_->ListAmbiguities(
      As("viewerobot-token-01234567-0123456").get(), {}, &ambiguities);
  EXPECT_EQ(no_log.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(no_log.error_message(),
            "ambiguities are read from the experience log, and this aibod keeps no "
            "experience store (set state_dir in the config file)");
  grpc::Status anonymous = policy_->ListAmbiguities(As("").get(), {}, &ambiguities);
  EXPECT_EQ(anonymous.error_code(), grpc::StatusCode::UNAUTHENTICATED);
}

TEST_F(ServerServicesTest, ASecondRobotLinkIsRefusedNamingTheHolder) {
  auto link = v1::RobotLink::NewStub(channel_);
  auto first_ctx = As("robot-token-01234567");
  auto first = link->Connect(first_ctx.get());
  v1::StatusReply status;
  for (int i = 0; i < 200 && !status.robot_linked(); ++i) {
    ASSERT_TRUE(
        control_->GetStatus(As("viewerobot-token-01234567-0123456").get(), {}, &status)
            .ok());
    if (!status.robot_linked()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(status.robot_linked());

  auto second_ctx = As("robot-token-01234567");
  auto second = link->Connect(second_ctx.get());
  grpc::Status refused = second->Finish();
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(refused.error_message(), "robot link is held by " + status.robot_peer());

  first->WritesDone();
  EXPECT_TRUE(first->Finish().ok());
}

}  // namespace
}  // namespace aibo::server
