#include "server/security.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <string>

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

// The local socket is trusted by its file permissions: a call there without
// a token has local_role; with one, the token's role; a bad one is refused.
TEST(ServerTokenAuthTest, OnTheLocalSocketATokenIsOptional) {
  StatusOr<TokenAuth> auth = TokenAuth::Parse(kTokens);
  ASSERT_TRUE(auth.ok()) << auth.status().ToString();
  constexpr Via kLocal = Via::kLocalSocket;
  EXPECT_TRUE(auth->Check("", Role::kOperator, kLocal).ok());
  EXPECT_TRUE(auth->CheckExport("", kLocal).ok());
  EXPECT_EQ(auth->Check("", Role::kOperator).code(), StatusCode::kUnauthenticated);
  EXPECT_EQ(auth->Check("", Role::kRobot, kLocal).code(), StatusCode::kPermissionDenied);
  EXPECT_TRUE(auth->Check("Bearer robot-token-0123456789", Role::kRobot, kLocal).ok());
  EXPECT_EQ(auth->Check("Bearer view-token-0123456789", Role::kOperator, kLocal).code(),
            StatusCode::kPermissionDenied);
  EXPECT_EQ(auth->Check("Bearer nope-nope-nope-nope", Role::kViewer, kLocal).code(),
            StatusCode::kUnauthenticated);
  auth->set_local_role(Role::kViewer);
  const Status refused = auth->Check("", Role::kOperator, kLocal);
  EXPECT_EQ(refused.code(), StatusCode::kPermissionDenied);
  EXPECT_NE(refused.message().find("local_role"), std::string::npos) << refused.message();
  EXPECT_TRUE(auth->Check("", Role::kViewer, kLocal).ok());
  EXPECT_EQ(auth->CheckExport("", kLocal).code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(RoleFromName("robot"), Role::kRobot);
  EXPECT_EQ(RoleFromName("admin"), std::nullopt);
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

TEST(ServerTokenAuthTest, BearerSchemeIsCaseInsensitive) {
  StatusOr<TokenAuth> auth = TokenAuth::Parse(kTokens);
  ASSERT_TRUE(auth.ok()) << auth.status().ToString();
  // RFC 6750 section 2.1 with RFC 7235: the scheme is case-insensitive.
  EXPECT_TRUE(auth->Check("bearer view-token-0123456789", Role::kViewer).ok());
  EXPECT_TRUE(auth->Check("BEARER view-token-0123456789", Role::kViewer).ok());
  EXPECT_TRUE(auth->Check("BeArEr  view-token-0123456789", Role::kViewer).ok());
  EXPECT_EQ(auth->Check("Bearerview-token-0123456789", Role::kViewer).code(),
            StatusCode::kUnauthenticated);
  EXPECT_EQ(auth->Check("Basic view-token-0123456789", Role::kViewer).code(),
            StatusCode::kUnauthenticated);
  EXPECT_EQ(auth->Check("bearer", Role::kViewer).code(), StatusCode::kUnauthenticated);
}

TEST(ServerTokenAuthTest, ExportNeedsAnOperatorOrAGrantedViewer) {
  StatusOr<TokenAuth> auth = TokenAuth::Parse(
      "viewer view-token-0123456789\n"
      "viewer export-token-0123456789 export\n"
      "operator op-token-0123456789\n"
      "robot robot-token-0123456789\n");
  ASSERT_TRUE(auth.ok()) << auth.status().ToString();
  Status viewer = auth->CheckExport("Bearer view-token-0123456789");
  EXPECT_EQ(viewer.code(), StatusCode::kPermissionDenied);
  EXPECT_NE(viewer.message().find("export"), std::string::npos) << viewer.message();
  EXPECT_TRUE(auth->CheckExport("Bearer export-token-0123456789").ok());
  EXPECT_TRUE(auth->CheckExport("Bearer op-token-0123456789").ok());
  EXPECT_EQ(auth->CheckExport("Bearer robot-token-0123456789").code(),
            StatusCode::kPermissionDenied);
  EXPECT_EQ(auth->CheckExport("").code(), StatusCode::kUnauthenticated);
  // The grant adds to a viewer; it does not make one an operator.
  EXPECT_EQ(auth->Check("Bearer export-token-0123456789", Role::kOperator).code(),
            StatusCode::kPermissionDenied);
  EXPECT_TRUE(TokenAuth().CheckExport("").ok());
}

TEST(ServerTokenAuthTest, UnknownGrantsAndRobotGrantsAreRefused) {
  StatusOr<TokenAuth> bad = TokenAuth::Parse("viewer view-token-0123456789 teleop\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("line 1: unknown grant 'teleop'"),
            std::string::npos)
      << bad.status().message();
  EXPECT_FALSE(TokenAuth::Parse("robot robot-token-0123456789 export\n").ok());
  EXPECT_FALSE(TokenAuth::Parse("viewer view-token-0123456789 export more\n").ok());
}

// A token file written with `mode`, removed afterwards.
class TokenFile {
 public:
  explicit TokenFile(mode_t mode)
      : path_("/tmp/aibo-security-test-" + std::to_string(getpid()) + "-" +
              std::to_string(mode)) {
    std::ofstream(path_) << "viewer view-token-0123456789\n";
    chmod(path_.c_str(), mode);
  }
  ~TokenFile() { unlink(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(ServerTokenAuthTest, TokenFilesReadableByOthersThanTheOwnerAreRefused) {
  EXPECT_TRUE(TokenAuth::LoadFile(TokenFile(0600).path()).ok());
  EXPECT_TRUE(TokenAuth::LoadFile(TokenFile(0400).path()).ok());
  for (const mode_t mode : {0640, 0604, 0660, 0644}) {
    TokenFile file(mode);
    StatusOr<TokenAuth> auth = TokenAuth::LoadFile(file.path());
    ASSERT_FALSE(auth.ok()) << std::oct << mode;
    EXPECT_EQ(auth.status().code(), StatusCode::kFailedPrecondition);
    char shown[8];
    std::snprintf(shown, sizeof shown, "%04o", static_cast<unsigned>(mode));
    EXPECT_NE(auth.status().message().find("'" + file.path() + "' has mode " + shown),
              std::string::npos)
        << auth.status().message();
  }
}

TEST(ServerListenPolicyTest, LoopbackIsParsedNotMatchedAsAPrefix) {
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackAddress("127.255.3.4:80"));
  EXPECT_TRUE(IsLoopbackAddress("::1"));
  EXPECT_TRUE(IsLoopbackAddress("[::1]"));
  EXPECT_TRUE(IsLoopbackAddress("[::ffff:127.0.0.1]:9464"));
  EXPECT_TRUE(IsLoopbackAddress("localhost"));
  EXPECT_FALSE(IsLoopbackAddress("127.no-such-host.invalid:50051"));
  EXPECT_FALSE(IsLoopbackAddress("127.0.0.1.example.com:1"));
  EXPECT_FALSE(IsLoopbackAddress("localhost.example.com:1"));
  EXPECT_FALSE(IsLoopbackAddress("LOCALHOST.evil:1"));
  EXPECT_FALSE(IsLoopbackAddress("128.0.0.1:1"));
  EXPECT_FALSE(IsLoopbackAddress("[::1]x:1"));
  EXPECT_FALSE(IsLoopbackAddress("[::2]:1"));
  EXPECT_FALSE(IsLoopbackAddress(""));
  EXPECT_EQ(CheckListenPolicy("127.no-such-host.invalid:1", false, false).code(),
            StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace aibo::server
