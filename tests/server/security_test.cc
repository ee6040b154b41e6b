#include "server/security.h"

#include <gtest/gtest.h>

namespace aibo::server {
namespace {

constexpr char kTokens[] =
    "# comment\n"
    "viewer  view-token-0123456789\n"
    "operator op-token-0123456789 # trailing comment\n"
    "robot robot-token-0123456789\n";

TEST(ServerTokenAuthTest, RolesAreChecked) {
  StatusOr<TokenAuth> auth = TokenAuth::Parse(kTokens);
  ASSERT_TRUE(auth.ok()) << auth.status().ToString();
  EXPECT_TRUE(auth->Check("Bearer view-token-0123456789", Role::kViewer).ok());
  EXPECT_TRUE(auth->Check("Bearer op-token-0123456789", Role::kViewer).ok());
  EXPECT_TRUE(auth->Check("Bearer op-token-0123456789", Role::kOperator).ok());
  EXPECT_EQ(auth->Check("Bearer view-token-0123456789", Role::kOperator).code(),
            StatusCode::kPermissionDenied);
  EXPECT_EQ(auth->Check("Bearer robot-token-0123456789", Role::kViewer).code(),
            StatusCode::kPermissionDenied);
  EXPECT_EQ(auth->Check("Bearer op-token-0123456789", Role::kRobot).code(),
            StatusCode::kPermissionDenied);
  EXPECT_EQ(auth->Check("", Role::kViewer).code(), StatusCode::kUnauthenticated);
  EXPECT_EQ(auth->Check("Bearer nope-nope-nope-nope", Role::kViewer).code(),
            StatusCode::kUnauthenticated);
  EXPECT_EQ(auth->Check("view-token-0123456789", Role::kViewer).code(),
            StatusCode::kUnauthenticated);
}

TEST(ServerTokenAuthTest, OpenAccessWithoutAFile) {
  TokenAuth open;
  EXPECT_FALSE(open.enabled());
  EXPECT_TRUE(open.Check("", Role::kOperator).ok());
}

TEST(ServerTokenAuthTest, MalformedLinesAreNamed) {
  StatusOr<TokenAuth> bad =
      TokenAuth::Parse("viewer abcdefghijklmnopq\nwizard abcdefghijklmnopq\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("line 2"), std::string::npos);
  EXPECT_FALSE(TokenAuth::Parse("viewer short\n").ok());
  EXPECT_FALSE(TokenAuth::Parse("# nothing\n").ok());
}

TEST(ServerListenPolicyTest, LoopbackIsFreeOthersNeedTlsAndTokens) {
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1:50051"));
  EXPECT_TRUE(IsLoopbackAddress("localhost:1"));
  EXPECT_TRUE(IsLoopbackAddress("[::1]:1"));
  EXPECT_FALSE(IsLoopbackAddress("0.0.0.0:50051"));
  EXPECT_FALSE(IsLoopbackAddress("[::]:50051"));
  EXPECT_FALSE(IsLoopbackAddress("192.168.1.2:50051"));
  EXPECT_TRUE(CheckListenPolicy("127.0.0.1:1", false, false).ok());
  EXPECT_EQ(CheckListenPolicy("0.0.0.0:1", true, false).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(CheckListenPolicy("0.0.0.0:1", false, true).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_TRUE(CheckListenPolicy("0.0.0.0:1", true, true).ok());
}

}  // namespace
}  // namespace aibo::server
