#include "clients/dash/detail/http_handler.h"

#include <gtest/gtest.h>

#include <string>

namespace aibo::dash::detail {
namespace {

using Kind = HttpAction::Kind;

HttpHandlerOptions Options() {
  return {.allow_remote = false, .snapshot = [] { return std::string("{\"n\":1}"); }};
}

TEST(DashHttpHandlerTest, BytesOfOneRequestGetTheServersAnswer) {
  HttpAction a = HandleRequestBytes(
      "GET /api/snapshot HTTP/1.1\r\nHost: 127.0.0.1:8080\r\n\r\n", Options());
  ASSERT_EQ(a.kind, Kind::kRespond);
  EXPECT_EQ(a.response.result_int(), 200);
  EXPECT_EQ(a.response.body(), "{\"n\":1}");
  EXPECT_EQ(a.response[http::field::content_length], "7");
  EXPECT_TRUE(a.response.keep_alive());

  a = HandleRequestBytes("HEAD / HTTP/1.0\r\nHost: localhost\r\n\r\n", Options());
  ASSERT_EQ(a.kind, Kind::kRespond);
  EXPECT_EQ(a.response.result_int(), 200);
  EXPECT_TRUE(a.response.body().empty());
  EXPECT_NE(a.response[http::field::content_length], "0");
  EXPECT_FALSE(a.response.keep_alive());
}

TEST(DashHttpHandlerTest, ModeChangesAndUpgradesAreLeftToTheSession) {
  const std::string body = R"({"mode":"teach"})";
  HttpAction a = HandleRequestBytes(
      "POST /api/mode HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer t\r\n"
      "Content-Length: " +
          std::to_string(body.size()) + "\r\n\r\n" + body,
      Options());
  ASSERT_EQ(a.kind, Kind::kSetMode);
  EXPECT_EQ(a.mode, "teach");
  EXPECT_EQ(a.authorization, "Bearer t");

  a = HandleRequestBytes(
      "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: Upgrade\r\n"
      "Upgrade: websocket\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
      "Sec-WebSocket-Version: 13\r\n\r\n",
      Options());
  EXPECT_EQ(a.kind, Kind::kUpgrade);
}

TEST(DashHttpHandlerTest, NothingOrACutRequestIsAsAClosedConnection) {
  EXPECT_EQ(HandleRequestBytes("", Options()).kind, Kind::kClose);
  HttpAction a = HandleRequestBytes("GET / HTTP/1.1\r\nHost: 127.0", Options());
  ASSERT_EQ(a.kind, Kind::kRespond);
  EXPECT_EQ(a.response.result_int(), 400);
  EXPECT_FALSE(a.response.keep_alive());
  a = HandleRequestBytes(
      "POST /api/mode HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 70000\r\n\r\n{",
      Options());
  EXPECT_EQ(a.response.result_int(), 413);
}

TEST(DashHttpHandlerTest, ModeRepliesMapToHttpStatuses) {
  EXPECT_EQ(ModeResponse(std::string("{}"), 11, true).result_int(), 200);
  const Response r =
      ModeResponse(Status(StatusCode::kPermissionDenied, "viewer"), 11, true);
  EXPECT_EQ(r.result_int(), 403);
  EXPECT_NE(r.body().find("PERMISSION_DENIED"), std::string::npos) << r.body();
}

}  // namespace
}  // namespace aibo::dash::detail
