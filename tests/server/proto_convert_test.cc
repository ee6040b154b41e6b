#include "server/proto_convert.h"

#include <gtest/gtest.h>

#include <variant>

namespace aibo::server {
namespace {

namespace v1 = aibo::v1;

TEST(ServerProtoConvertTest, AFrameKeepsEveryReadingKindThroughTheBrainAndBack) {
  v1::BridgeMessage m;
  auto* f = m.mutable_frame();
  f->set_seq(12);
  f->set_robot_time_ms(3400);
  f->add_values()->set_name("none");
  auto* raw = f->add_values();
  raw->set_name("Distance");
  raw->set_raw(-5);
  auto* real = f->add_values();
  real->set_name("Head_Tilt");
  real->set_real(0.25);
  auto* text = f->add_values();
  text->set_name("Pink_Ball");
  text->set_unparsed("n/a");

  BridgeEvent e = FromProto(m);
  const auto* frame = std::get_if<SensorFrame>(&e.kind);
  ASSERT_NE(frame, nullptr);
  ASSERT_EQ(frame->values.size(), 4u);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(frame->values[0].value));
  EXPECT_EQ(std::get<int64_t>(frame->values[1].value), -5);
  EXPECT_EQ(std::get<double>(frame->values[2].value), 0.25);
  EXPECT_EQ(std::get<std::string>(frame->values[3].value), "n/a");

  v1::Event published = ToProto(BrainEvent{*frame});
  EXPECT_EQ(published.frame().SerializeAsString(), m.frame().SerializeAsString());
}

TEST(ServerProtoConvertTest, TeleopUpdatesNameTheirActionsAndKeepTheirCodes) {
  v1::TeleopUpdate taken = ToProto(
      TeleopUpdate{4, TeleopUpdate::ActionTaken{learning::ActionId{3},
                                                learning::ActionSource::kPerson, 9}});
  EXPECT_EQ(taken.seq(), 4u);
  EXPECT_EQ(taken.action().action().id(), 3);
  EXPECT_EQ(taken.action().action().name(),
            std::string(learning::ActionName(learning::ActionId{3})));
  EXPECT_EQ(taken.action().source(), v1::ACTION_SOURCE_PERSON);
  EXPECT_EQ(taken.action().command_id(), 9u);

  v1::TeleopUpdate rejected = ToProto(
      TeleopUpdate{5, TeleopUpdate::Rejected{StatusCode::kFailedPrecondition, "no"}});
  EXPECT_EQ(rejected.rejected().code(), 9);
  EXPECT_EQ(rejected.rejected().message(), "no");

  EXPECT_EQ(ToProto(TeleopUpdate{}).kind_case(), v1::TeleopUpdate::KIND_NOT_SET);
}

TEST(ServerProtoConvertTest, OnlyTheParamsSetInARequestChange) {
  v1::SetParamsRequest r;
  r.mutable_params()->set_beta(4.5);
  r.mutable_params()->set_memory_length(0);
  r.set_reset_table(true);
  ParamsChange c = FromProto(r);
  EXPECT_EQ(c.beta, 4.5);
  EXPECT_EQ(c.memory_length, 0);
  EXPECT_FALSE(c.alpha.has_value());
  EXPECT_FALSE(c.sets_sensors);
  EXPECT_TRUE(c.reset_table);

  v1::LearnerParams out;
  ParamsInfo info;
  info.beta = 2;
  info.memory_length = 3;
  ToProto(info, &out);
  EXPECT_FALSE(out.has_alpha());
  EXPECT_EQ(out.beta(), 2);
  EXPECT_EQ(out.memory_length(), 3);
}

TEST(ServerProtoConvertTest, ATeleopRequestWithoutAKindStaysWithoutOne) {
  v1::TeleopRequest r;
  r.set_seq(8);
  TeleopCommand c = FromProto(r);
  EXPECT_EQ(c.seq, 8u);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(c.kind));
  r.set_command(17);
  c = FromProto(r);
  ASSERT_TRUE(std::holds_alternative<TeleopCommand::Command>(c.kind));
  EXPECT_EQ(std::get<TeleopCommand::Command>(c.kind).action_id, 17);
}

}  // namespace
}  // namespace aibo::server
