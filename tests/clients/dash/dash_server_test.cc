// DashServer and AibodLink: the HTTP routes, the WebSocket fan-out and its
// slow-client drop, mode changes with and without a token - against the real
// aibod (tests/integration/daemon_harness.h) with a token file - and the
// aibo-dash binary's start-up refusals.
#include "clients/dash/dash_server.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "clients/dash/aibod_link.h"
#include "clients/dash/dash_model.h"
#include "clients/dash/fan_out.h"
#include "common/child_process.h"
#include "tests/clients/dash/dash_test_client.h"
#include "tests/integration/daemon_harness.h"

namespace aibo::dash {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using nlohmann::json;
using std::chrono::milliseconds;

constexpr char kOperator[] = "operator-secret-0123456789";
constexpr char kViewer[] = "viewer-secret-0123456789";
constexpr char kRobot[] = "robot-secret-0123456789";

// A WebSocket client on /ws whose reader thread queues every message; a
// "slow" one does not read until told to.
class WsClient {
 public:
  explicit WsClient(int port, bool read_now = true) : ws_(io_) {
    ws_.next_layer().open(tcp::v4());
    // A small, fixed receive buffer: what a slow client cannot take backs up
    // to the server at once.
    if (!read_now)
      ws_.next_layer().set_option(asio::socket_base::receive_buffer_size(64 * 1024));
    ws_.next_layer().connect(
        {asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
    ws_.read_message_max(64 * 1024 * 1024);
    ws_.handshake("127.0.0.1:" + std::to_string(port), "/ws");
    if (read_now) StartReading();
  }
  ~WsClient() {
    ::shutdown(ws_.next_layer().native_handle(), SHUT_RDWR);
    if (reader_.joinable()) reader_.join();
  }
  void StartReading() {
    reader_ = std::thread([this] {
      beast::flat_buffer buffer;
      beast::error_code ec;
      for (;;) {
        ws_.read(buffer, ec);
        if (ec) return;
        inbox.Push(json::parse(beast::buffers_to_string(buffer.data()), nullptr, false));
        buffer.consume(buffer.size());
      }
    });
  }
  std::optional<json> Next(const std::string& type,
                           const std::function<bool(const json&)>& pred = nullptr,
                           milliseconds timeout = milliseconds(10000)) {
    return inbox.WaitFor(
        [&](const json& m) {
          return m.is_object() && m.value("type", "") == type &&
                 (!pred || pred(m["data"]));
        },
        timeout);
  }

  Inbox<json> inbox;

 private:
  asio::io_context io_;
  websocket::stream<tcp::socket> ws_;
  std::thread reader_;
};

// --- the server on its own: routes, refusals, fan-out ---

class DashServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.listen = "127.0.0.1:0";
    options_.fan_out = &fan_;
    options_.snapshot = [] { return std::string(R"({"status":{"mode":"idle"}})"); };
    options_.set_mode = [](const std::string& mode,
                           const std::string& auth) -> StatusOr<std::string> {
      if (auth.empty()) return UnauthenticatedError("no token");
      return json{{"mode", mode}, {"previous", "idle"}}.dump();
    };
  }
  int Start() {
    server_ = std::make_unique<DashServer>(options_);
    StatusOr<int> port = server_->Start();
    EXPECT_TRUE(port.ok()) << port.status().ToString();
    return port.ok() ? *port : 0;
  }

  FanOut fan_;
  DashServerOptions options_;
  std::unique_ptr<DashServer> server_;
};

TEST_F(DashServerTest, ServesThePageItsAssetsAndTheSnapshot) {
  const int port = Start();
  const Reply page = Http(port, http::verb::get, "/");
  EXPECT_EQ(page.status, 200);
  EXPECT_EQ(page.content_type, "text/html; charset=utf-8");
  EXPECT_NE(page.body.find("<title>aibo-dash</title>"), std::string::npos);
  EXPECT_EQ(page.body.find("http://"), std::string::npos)
      << "the page loads nothing from elsewhere";
  const Reply script = Http(port, http::verb::get, "/dash.js");
  EXPECT_EQ(script.status, 200);
  EXPECT_NE(script.content_type.find("javascript"), std::string::npos);
  EXPECT_NE(script.body.find("new WebSocket"), std::string::npos);
  EXPECT_EQ(Http(port, http::verb::get, "/dash.css").status, 200);
  const Reply snap = Http(port, http::verb::get, "/api/snapshot?x=1");
  EXPECT_EQ(snap.status, 200);
  EXPECT_EQ(snap.content_type, "application/json");
  EXPECT_EQ(snap.Json()["status"]["mode"], "idle");
}

TEST_F(DashServerTest, BadRequestsGetAStatusAndAMessage) {
  const int port = Start();
  Reply r = Http(port, http::verb::get, "/no/such/page");
  EXPECT_EQ(r.status, 404);
  EXPECT_NE(r.Json()["error"].get<std::string>().find("/api/snapshot"),
            std::string::npos);

  r = Http(port, http::verb::post, "/api/mode", "teach please",
           {{"Authorization", "Bearer x"}});
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.Json()["error"].get<std::string>().find("not JSON"), std::string::npos)
      << r.body;

  r = Http(port, http::verb::post, "/api/mode", R"({"node":"teach"})",
           {{"Authorization", "Bearer x"}});
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.Json()["error"].get<std::string>().find("{\"mode\": NAME}"),
            std::string::npos)
      << r.body;

  r = Http(port, http::verb::post, "/api/mode", R"({"mode":3})");
  EXPECT_EQ(r.status, 400);

  r = Http(port, http::verb::get, "/api/mode");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.allow, "POST");

  r = Http(port, http::verb::delete_, "/api/snapshot");
  EXPECT_EQ(r.status, 405);

  r = Http(port, http::verb::get, "/ws");
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.Json()["error"].get<std::string>().find("WebSocket"), std::string::npos);

  r = Http(port, http::verb::post, "/api/mode", std::string(100 * 1024, 'x'));
  EXPECT_EQ(r.status, 413);
}

// A path, Host or Origin that is not UTF-8 is quoted in the error as U+FFFD;
// it once threw out of the server's thread and ended aibo-dash.
TEST_F(DashServerTest, BytesThatAreNotUtf8GetAnErrorAndTheServerStaysUp) {
  const int port = Start();
  Reply r = Http(port, http::verb::get, "/caf\xff\xfe");
  EXPECT_EQ(r.status, 404);
  EXPECT_NE(r.Json()["error"].get<std::string>().find("caf\uFFFD"), std::string::npos)
      << r.body;
  r = Http(port, http::verb::get, "/", "", {}, "\xc3(:80");
  EXPECT_EQ(r.status, 403);
  EXPECT_TRUE(r.Json().is_object()) << r.body;
  r = Http(port, http::verb::post, "/api/mode", R"({"mode":"teach"})",
           {{"Origin", "http://\xe2\x82"}});
  EXPECT_EQ(r.status, 403);
  EXPECT_TRUE(r.Json().is_object()) << r.body;
  EXPECT_EQ(Http(port, http::verb::get, "/").status, 200);
}

TEST_F(DashServerTest, ErrorsQuoteAtMost64BytesOfTheRequest) {
  const int port = Start();
  const std::string long_name(4000, 'p');
  Reply r = Http(port, http::verb::get, "/" + long_name);
  EXPECT_EQ(r.status, 404);
  EXPECT_NE(r.body.find("/" + std::string(63, 'p') + "..."), std::string::npos) << r.body;
  EXPECT_LT(r.body.size(), 300u);
  r = Http(port, http::verb::get, "/", "", {}, long_name + ".example");
  EXPECT_EQ(r.status, 403);
  EXPECT_LT(r.body.size(), 300u);
  r = Http(port, http::verb::post, "/api/mode", R"({"mode":"teach"})",
           {{"Origin", "http://" + long_name}});
  EXPECT_EQ(r.status, 403);
  EXPECT_LT(r.body.size(), 300u);
  r = Http(port, http::verb::put, "/" + long_name);
  EXPECT_EQ(r.status, 405);
  EXPECT_LT(r.body.size(), 300u);
}

TEST_F(DashServerTest, ModeErrorsMapToHttpStatuses) {
  const int port = Start();
  Reply r = Http(port, http::verb::post, "/api/mode", R"({"mode":"teach"})");
  EXPECT_EQ(r.status, 401);
  EXPECT_EQ(r.Json()["code"], "UNAUTHENTICATED");
  EXPECT_EQ(r.Json()["error"], "no token");
  r = Http(port, http::verb::post, "/api/mode", R"({"mode":"teach"})",
           {{"Authorization", "Bearer t"}});
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.Json()["mode"], "teach");
}

TEST_F(DashServerTest, AnswersOnlyLoopbackHostNames) {
  const int port = Start();
  EXPECT_EQ(Http(port, http::verb::get, "/", "", {}, "localhost:8080").status, 200);
  EXPECT_EQ(Http(port, http::verb::get, "/", "", {}, "[::1]:8080").status, 200);
  const Reply r = Http(port, http::verb::get, "/api/snapshot", "", {}, "evil.example:80");
  EXPECT_EQ(r.status, 403);
  EXPECT_NE(r.Json()["error"].get<std::string>().find("evil.example"), std::string::npos);
}

TEST_F(DashServerTest, PagesOfOtherOriginsCannotUseTheWebSocketOrPost) {
  const int port = Start();
  const std::string host = "127.0.0.1:" + std::to_string(port);
  const std::map<std::string, std::string> upgrade = {
      {"Upgrade", "websocket"},
      {"Connection", "Upgrade"},
      {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="},
      {"Sec-WebSocket-Version", "13"}};
  auto with_origin = [&](std::map<std::string, std::string> h,
                         const std::string& origin) {
    h["Origin"] = origin;
    return h;
  };
  Reply r =
      Http(port, http::verb::get, "/ws", "", with_origin(upgrade, "http://evil.example"));
  EXPECT_EQ(r.status, 403);
  EXPECT_NE(r.Json()["error"].get<std::string>().find("evil.example"), std::string::npos);
  r = Http(port, http::verb::post, "/api/mode", R"({"mode":"teach"})",
           with_origin({{"Authorization", "Bearer t"}}, "http://evil.example"));
  EXPECT_EQ(r.status, 403);
  r = Http(port, http::verb::post, "/api/mode", R"({"mode":"teach"})",
           with_origin({{"Authorization", "Bearer t"}}, "http://" + host));
  EXPECT_EQ(r.status, 200) << r.body;
  // The page's own origin upgrades (101 Switching Protocols).
  asio::io_context io;
  tcp::socket socket(io);
  socket.connect(
      {asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
  http::request<http::empty_body> req{http::verb::get, "/ws", 11};
  req.set(http::field::host, host);
  for (const auto& [k, v] : with_origin(upgrade, "http://" + host)) req.set(k, v);
  http::write(socket, req);
  beast::flat_buffer buffer;
  http::response_parser<http::empty_body> res;
  http::read_header(socket, buffer, res);
  EXPECT_EQ(res.get().result_int(), 101u);
}

TEST_F(DashServerTest, RefusesANonLoopbackListenAddressUnlessAllowed) {
  options_.listen = "0.0.0.0:0";
  DashServer refused(options_);
  StatusOr<int> port = refused.Start();
  ASSERT_FALSE(port.ok());
  EXPECT_EQ(port.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(port.status().message().find("--allow-remote"), std::string::npos);

  options_.listen = "no-port-here";
  EXPECT_FALSE(DashServer(options_).Start().ok());
  options_.listen = "127.0.0.1:99999";
  EXPECT_NE(DashServer(options_).Start().status().message().find("99999"),
            std::string::npos);

  options_.listen = "0.0.0.0:0";
  options_.allow_remote = true;
  DashServer allowed(options_);
  EXPECT_TRUE(allowed.Start().ok());
}

TEST_F(DashServerTest, EveryWebSocketClientGetsTheSnapshotThenEveryMessage) {
  const int port = Start();
  std::vector<std::unique_ptr<WsClient>> clients;
  for (int i = 0; i < 3; ++i) {
    clients.push_back(std::make_unique<WsClient>(port));
    auto first = clients.back()->inbox.WaitFor([](const json&) { return true; });
    ASSERT_TRUE(first);
    EXPECT_EQ((*first)["type"], "snapshot");
    EXPECT_EQ((*first)["data"]["status"]["mode"], "idle");
  }
  for (int i = 0; i < 20; ++i) {
    fan_.Publish(DashModel::Envelope("tick", json{{"i", i}}.dump()));
  }
  for (auto& c : clients) {
    for (int i = 0; i < 20; ++i) {
      auto m = c->inbox.WaitFor([](const json&) { return true; });
      ASSERT_TRUE(m);
      EXPECT_EQ((*m)["type"], "tick");
      EXPECT_EQ((*m)["data"]["i"], i);
    }
  }
  clients.clear();
  // Closed pages leave the fan-out.
  for (int i = 0; i < 200 && fan_.subscribers() > 0; ++i)
    std::this_thread::sleep_for(milliseconds(10));
  EXPECT_EQ(fan_.subscribers(), 0u);
}

TEST_F(DashServerTest, ASlowClientDropsItsOwnOldestMessagesAndNeverSlowsTheOthers) {
  options_.client_queue = 8;
  const int port = Start();
  WsClient fast(port);
  WsClient slow(port, /*read_now=*/false);
  ASSERT_TRUE(fast.Next("snapshot"));
  for (int i = 0; i < 200 && fan_.subscribers() < 2; ++i)
    std::this_thread::sleep_for(milliseconds(10));
  ASSERT_EQ(fan_.subscribers(), 2u);

  // 64 KiB a message: 12.5 MiB in all, far more than the socket buffers hold.
  const std::string pad(64 * 1024, 'x');
  constexpr int kMessages = 200;
  for (int i = 0; i < kMessages; ++i) {
    fan_.Publish(DashModel::Envelope("tick", json{{"i", i}, {"pad", pad}}.dump()));
    // The fast client has each message while the slow one reads nothing.
    auto m = fast.inbox.WaitFor([](const json&) { return true; });
    ASSERT_TRUE(m) << "the fast client stalled at message " << i;
    ASSERT_EQ((*m)["type"], "tick") << (*m)["type"];
    ASSERT_EQ((*m)["data"]["i"], i);
  }

  slow.StartReading();
  ASSERT_TRUE(slow.Next("snapshot"));
  uint64_t received = 0, dropped = 0;
  int last = -1;
  while (last < kMessages - 1) {
    auto m = slow.inbox.WaitFor([](const json&) { return true; });
    ASSERT_TRUE(m) << "the slow client got no further than message " << last;
    if ((*m)["type"] == "dropped") {
      dropped += (*m)["data"]["count"].get<uint64_t>();
      continue;
    }
    const int i = (*m)["data"]["i"];
    EXPECT_GT(i, last) << "in order";
    last = i;
    ++received;
  }
  EXPECT_GT(dropped, 0u);
  EXPECT_EQ(received + dropped, static_cast<uint64_t>(kMessages));
}

TEST_F(DashServerTest, PastTheConnectionCapANewConnectionIsAnswered503) {
  options_.max_connections = 3;
  const int port = Start();
  std::vector<int> held;
  for (int i = 0; i < 3; ++i) held.push_back(ConnectRaw(port));
  for (int i = 0; i < 200 && server_->connections() < 3; ++i)
    std::this_thread::sleep_for(milliseconds(10));
  ASSERT_EQ(server_->connections(), 3u);
  const int extra = ConnectRaw(port);
  ASSERT_GE(extra, 0);
  bool closed = false;
  const std::string reply = ReadUntilClosed(extra, milliseconds(10000), &closed);
  ::close(extra);
  EXPECT_TRUE(closed);
  EXPECT_NE(reply.find("503"), std::string::npos) << reply;
  EXPECT_NE(reply.find("--max-connections"), std::string::npos) << reply;
  EXPECT_GE(server_->turned_away(), 1u);
  for (int fd : held) ::close(fd);
  // The slots free with the connections.
  Reply page;
  for (int i = 0; i < 100 && page.status != 200; ++i) {
    page = Http(port, http::verb::get, "/");
    if (page.status != 200) std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_EQ(page.status, 200);
}

TEST_F(DashServerTest, AConnectionThatSendsNoRequestIsClosedAfterTheIdleTimeout) {
  options_.idle_timeout = milliseconds(300);
  const int port = Start();
  const int fd = ConnectRaw(port);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::send(fd, "GET / HTTP/1.1\r\n", 16, 0), 16);  // and never the rest
  bool closed = false;
  ReadUntilClosed(fd, milliseconds(10000), &closed);
  ::close(fd);
  EXPECT_TRUE(closed) << "a half-sent request kept its connection";
}

TEST_F(DashServerTest, APageThatStopsReadingIsDroppedAfterTheSendTimeout) {
  options_.send_timeout = milliseconds(500);
  const int port = Start();
  WsClient slow(port, /*read_now=*/false);
  for (int i = 0; i < 200 && fan_.subscribers() < 1; ++i)
    std::this_thread::sleep_for(milliseconds(10));
  ASSERT_EQ(fan_.subscribers(), 1u);
  // Far more than the socket buffers hold, so a write stays unfinished.
  const std::string pad(256 * 1024, 'x');
  for (int i = 0; i < 200 && fan_.subscribers() > 0; ++i) {
    fan_.Publish(DashModel::Envelope("tick", json{{"i", i}, {"pad", pad}}.dump()));
    std::this_thread::sleep_for(milliseconds(10));
  }
  for (int i = 0; i < 1000 && fan_.subscribers() > 0; ++i)
    std::this_thread::sleep_for(milliseconds(10));
  EXPECT_EQ(fan_.subscribers(), 0u) << "a page that reads nothing is still served";
  for (int i = 0; i < 1000 && server_->connections() > 0; ++i)
    std::this_thread::sleep_for(milliseconds(10));
  EXPECT_EQ(server_->connections(), 0u);
}

TEST_F(DashServerTest, AWebSocketMessageOverTheLimitClosesThatConnectionOnly) {
  options_.max_message_bytes = 1024;
  const int port = Start();
  asio::io_context io;
  websocket::stream<tcp::socket> ws(io);
  ws.next_layer().connect(
      {asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
  ws.handshake("127.0.0.1:" + std::to_string(port), "/ws");
  beast::flat_buffer buffer;
  ws.read(buffer);  // the snapshot
  ws.write(asio::buffer(std::string(2048, 'x')));
  beast::error_code ec;
  for (int i = 0; i < 10 && !ec; ++i) ws.read(buffer, ec);
  // The close frame says why. Beast's client then tears the connection down
  // itself, and that shutdown may find the server already gone (ENOTCONN):
  // either way the page was told.
  EXPECT_TRUE(ec == websocket::error::closed || ec == asio::error::not_connected)
      << ec.message();
  EXPECT_EQ(ws.reason().code, websocket::close_code::too_big);
  EXPECT_EQ(Http(port, http::verb::get, "/").status, 200);
}

// --- with the real aibod ---

std::string WriteTokenFile(const std::string& dir) {
  const std::string path = dir + "/tokens";
  std::ofstream(path) << "operator " << kOperator << "\nviewer " << kViewer << "\nrobot "
                      << kRobot << "\n";
  chmod(path.c_str(), 0600);
  return path;
}

// The dashboard's parts wired as aibo-dash wires them, against `address`.
class DashUnderTest {
 public:
  explicit DashUnderTest(const std::string& address) {
    model_ = std::make_unique<DashModel>(
        DashModelOptions{.fan_out = &fan_, .recent_limit = 50});
    AibodLinkOptions lo;
    lo.aibod = clients::Connection(address, kViewer);
    lo.model = model_.get();
    lo.status_interval = milliseconds(100);
    lo.backoff_initial = milliseconds(100);
    lo.backoff_max = milliseconds(400);
    link_ = std::make_unique<AibodLink>(lo);
    DashServerOptions o;
    o.listen = "127.0.0.1:0";
    o.fan_out = &fan_;
    o.snapshot = [this] { return model_->Snapshot(); };
    o.set_mode = [this](const std::string& mode, const std::string& auth) {
      return link_->SetMode(mode, auth);
    };
    server_ = std::make_unique<DashServer>(o);
    StatusOr<int> port = server_->Start();
    EXPECT_TRUE(port.ok()) << port.status().ToString();
    port_ = port.ok() ? *port : 0;
    link_->Start();
  }
  ~DashUnderTest() {
    link_->Stop();  // the publishers first, then the server they publish to
    server_->Stop();
  }
  int port() const { return port_; }
  // Polls /api/snapshot until pred holds; the last snapshot either way.
  json WaitForSnapshot(const std::function<bool(const json&)>& pred) const {
    json snap;
    for (int i = 0; i < 200; ++i) {
      snap = Http(port_, http::verb::get, "/api/snapshot").Json();
      // A failed request (no answer, not JSON) is no snapshot: ask again.
      if (snap.is_object() && pred(snap)) break;
      std::this_thread::sleep_for(milliseconds(50));
    }
    return snap;
  }

 private:
  FanOut fan_;
  std::unique_ptr<DashModel> model_;
  std::unique_ptr<AibodLink> link_;
  std::unique_ptr<DashServer> server_;
  int port_ = 0;
};

// The value at a JSON pointer ("/link/connected"), null where the snapshot
// has none yet: a snapshot holds only what the link has reported so far, and
// a const operator[] on a missing key is undefined.
json At(const json& s, const std::string& pointer) {
  const json::json_pointer p(pointer);
  return s.is_object() && s.contains(p) ? s.at(p) : json();
}

bool Connected(const json& s) { return At(s, "/link/connected") == true; }

class DashWithAibodTest : public ::testing::Test {
 protected:
  DashWithAibodTest() : tokens_dir_(MakeDir()), daemon_(WithTokens(tokens_dir_)) {}
  ~DashWithAibodTest() override { std::filesystem::remove_all(tokens_dir_); }
  static std::string MakeDir() {
    char tmpl[] = "/tmp/aibo-dash-test-XXXXXX";
    return mkdtemp(tmpl);
  }
  static testing::DaemonOptions WithTokens(const std::string& dir) {
    testing::DaemonOptions o;
    o.extra_args = {"--token-file", WriteTokenFile(dir)};
    // Feedback after an ending the robot reached itself judges it, however slow.
    o.root_toml = "ending_feedback_ms = 600000";
    return o;
  }
  void SetUp() override {
    ASSERT_TRUE(daemon_.ok());
    dash_ = std::make_unique<DashUnderTest>(daemon_.address());
    port_ = dash_->port();
    ASSERT_GT(port_, 0);
  }
  void TearDown() override { dash_.reset(); }
  json WaitForSnapshot(const std::function<bool(const json&)>& pred) {
    return dash_->WaitForSnapshot(pred);
  }
  std::string AibodMode() {
    auto stub = aibo::v1::Control::NewStub(daemon_.channel());
    grpc::ClientContext ctx;
    testing::SetToken(&ctx, kViewer);
    aibo::v1::ModeReply reply;
    EXPECT_TRUE(stub->GetMode(&ctx, {}, &reply).ok());
    return reply.mode();
  }

  std::string tokens_dir_;
  testing::Daemon daemon_;
  std::unique_ptr<DashUnderTest> dash_;
  int port_ = 0;
};

TEST_F(DashWithAibodTest, SnapshotShowsTheLinkStatusAndParams) {
  const json snap = WaitForSnapshot([](const json& s) {
    return s.contains("status") && s.contains("params") && Connected(s);
  });
  EXPECT_EQ(At(snap, "/link/connected"), true) << snap.dump();
  EXPECT_EQ(At(snap, "/link/address"), daemon_.address());
  EXPECT_EQ(At(snap, "/status/mode"), "idle");
  EXPECT_EQ(At(snap, "/status/robot_linked"), false);
  EXPECT_FALSE(At(snap, "/status/remote_control_entries").is_null());
  EXPECT_FALSE(At(snap, "/status/positive_final_entries").is_null());
  EXPECT_FALSE(At(snap, "/status/negative_final_entries").is_null());
  EXPECT_EQ(At(snap, "/params/memory_length"), 1);
}

TEST_F(DashWithAibodTest, ModeChangeNeedsTheOperatorToken) {
  WaitForSnapshot(Connected);
  Reply r = Http(port_, http::verb::post, "/api/mode", R"({"mode":"teach"})");
  EXPECT_EQ(r.status, 401) << r.body;
  EXPECT_EQ(r.Json()["code"], "UNAUTHENTICATED");
  r = Http(port_, http::verb::post, "/api/mode", R"({"mode":"teach"})",
           {{"Authorization", std::string("Bearer ") + kViewer}});
  EXPECT_EQ(r.status, 403) << r.body;
  EXPECT_NE(r.Json()["error"].get<std::string>().find("operator"), std::string::npos)
      << r.body;
  EXPECT_EQ(AibodMode(), "idle");

  r = Http(port_, http::verb::post, "/api/mode", R"({"mode":"sleep"})",
           {{"Authorization", std::string("Bearer ") + kOperator}});
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_NE(r.Json()["error"].get<std::string>().find("sleep"), std::string::npos)
      << r.body;

  r = Http(port_, http::verb::post, "/api/mode", R"({"mode":"teach"})",
           {{"Authorization", std::string("Bearer ") + kOperator}});
  EXPECT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.Json()["mode"], "teach");
  EXPECT_EQ(r.Json()["previous"], "idle");
  EXPECT_EQ(AibodMode(), "teach");
  const json snap =
      WaitForSnapshot([](const json& s) { return At(s, "/status/mode") == "teach"; });
  EXPECT_EQ(At(snap, "/status/mode"), "teach");
}

TEST_F(DashWithAibodTest, EventsReachEveryPageWithThePolicyForTheNewState) {
  WaitForSnapshot(Connected);
  WsClient a(port_), b(port_);
  ASSERT_TRUE(a.Next("snapshot"));
  ASSERT_TRUE(b.Next("snapshot"));

  testing::FakeRobot robot(daemon_.channel(), kRobot);
  robot.Frame(1, 650, 1);
  auto distance_is = [](int mm) {
    return [mm](const json& e) {
      for (const json& v : e["frame"]["values"]) {
        if (v["name"] == "Distance" && v["raw"] == std::to_string(mm)) return true;
      }
      return false;
    };
  };
  for (WsClient* c : {&a, &b}) {
    EXPECT_TRUE(c->Next("robot_link",
                        [](const json& e) { return At(e, "/link/linked") == true; }));
    EXPECT_TRUE(c->Next("frame", distance_is(650)));
    // The policy for the robot's state: every enabled action with Q and p.
    auto policy = c->Next("policy", [](const json& p) { return p.contains("actions"); });
    ASSERT_TRUE(policy);
    EXPECT_EQ((*policy)["data"]["actions"].size(), 5u);
    EXPECT_TRUE((*policy)["data"].contains("explanation"));
  }

  const Reply r = Http(port_, http::verb::post, "/api/mode", R"({"mode":"teach"})",
                       {{"Authorization", std::string("Bearer ") + kOperator}});
  ASSERT_EQ(r.status, 200) << r.body;
  for (WsClient* c : {&a, &b}) {
    EXPECT_TRUE(c->Next("mode_change",
                        [](const json& e) { return At(e, "/mode/mode") == "teach"; }));
    EXPECT_TRUE(
        c->Next("status", [](const json& s) { return At(s, "/mode") == "teach"; }));
  }
}

TEST_F(DashWithAibodTest, AStateJudgedBothWaysIsListed) {
  WaitForSnapshot(Connected);
  WsClient page(port_);
  ASSERT_TRUE(page.Next("snapshot"));
  testing::FakeRobot robot(daemon_.channel(), kRobot);
  auto control = aibo::v1::Control::NewStub(daemon_.channel());
  ASSERT_TRUE(testing::SetModeOn(control.get(), "teach", kOperator).ok());
  testing::FakeTeleop teleop(daemon_.channel(), kOperator);
  ASSERT_TRUE(
      teleop.Next([](const aibo::v1::TeleopUpdate& u) { return u.has_accepted(); }));
  const auto frame_taken = [&page] {
    return page
        .Next("state", [](const json& e) { return At(e, "/state/transition") != true; })
        .has_value();
  };
  // Praised at 350 mm, scolded at 450 mm: one Distance bin, one state.
  testing::TeachSitDownAndJudge(robot, teleop, frame_taken, testing::kWalkForward, 350,
                                true, 10);
  testing::TeachSitDownAndJudge(robot, teleop, frame_taken, testing::kTurnLeft, 450,
                                false, 20);
  auto found = page.Next(
      "ambiguities", [](const json& e) { return At(e, "/ambiguity/cause") == "scold"; });
  ASSERT_TRUE(found);
  EXPECT_EQ(At((*found)["data"], "/ambiguity/entry/positive"), 1);
  const json snap = WaitForSnapshot([](const json& s) {
    return At(s, "/ambiguities/0/ambiguity/entry/negative") == 1;
  });
  EXPECT_EQ(At(snap, "/ambiguities").size(), 1u) << snap.dump();
}

TEST_F(DashWithAibodTest, ShowsWhenAibodGoesAway) {
  WaitForSnapshot(Connected);
  WsClient page(port_);
  ASSERT_TRUE(page.Next("snapshot"));
  EXPECT_EQ(daemon_.Stop(), 0);
  auto down =
      page.Next("link", [](const json& l) { return At(l, "/connected") == false; });
  ASSERT_TRUE(down);
  EXPECT_FALSE((*down)["data"]["error"].get<std::string>().empty());
  // It keeps retrying, with backoff, and says when the next try is.
  auto retry = page.Next("link", [](const json& l) {
    return l["connected"] == false && l["attempt"].get<int>() >= 2;
  });
  ASSERT_TRUE(retry);
  EXPECT_GT((*retry)["data"]["retry_in_ms"].get<int>(), 0);
}

// A loopback TCP relay to a port that can be changed: aibod "moves" behind
// one address, as when it is restarted.
class Relay {
 public:
  Relay() : acceptor_(io_, {asio::ip::make_address("127.0.0.1"), 0}) {
    Accept();
    thread_ = std::thread([this] { io_.run(); });
  }
  ~Relay() {
    io_.stop();
    thread_.join();
  }
  int port() const { return acceptor_.local_endpoint().port(); }
  std::string address() const { return "127.0.0.1:" + std::to_string(port()); }
  void SetTarget(int port) { target_ = port; }

 private:
  using Socket = std::shared_ptr<tcp::socket>;
  void Accept() {
    acceptor_.async_accept([this](beast::error_code ec, tcp::socket socket) {
      if (ec) return;
      auto down = std::make_shared<tcp::socket>(std::move(socket));
      auto up = std::make_shared<tcp::socket>(io_);
      up->async_connect({asio::ip::make_address("127.0.0.1"),
                         static_cast<unsigned short>(target_.load())},
                        [down, up](beast::error_code ec) {
                          if (ec) {
                            down->close(ec);
                            return;
                          }
                          Pipe(down, up);
                          Pipe(up, down);
                        });
      Accept();
    });
  }
  static void Pipe(Socket from, Socket to) {
    auto buf = std::make_shared<std::array<char, 16384>>();
    from->async_read_some(
        asio::buffer(*buf), [from, to, buf](beast::error_code ec, size_t n) {
          if (ec) {
            from->close(ec);
            to->close(ec);
            return;
          }
          asio::async_write(*to, asio::buffer(*buf, n),
                            [from, to, buf](beast::error_code ec, size_t) {
                              if (ec) {
                                from->close(ec);
                                to->close(ec);
                                return;
                              }
                              Pipe(from, to);
                            });
        });
  }

  asio::io_context io_;
  tcp::acceptor acceptor_;
  std::atomic<int> target_{0};
  std::thread thread_;
};

TEST(DashReconnectTest, ReconnectsWhenAibodComesBack) {
  char tmpl[] = "/tmp/aibo-dash-test-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  testing::DaemonOptions first_options;
  first_options.extra_args = {"--token-file", WriteTokenFile(dir)};
  auto first = std::make_unique<testing::Daemon>(first_options);
  ASSERT_TRUE(first->ok());
  Relay relay;
  relay.SetTarget(first->port());
  DashUnderTest dash(relay.address());
  json snap = dash.WaitForSnapshot(
      [](const json& s) { return Connected(s) && At(s, "/status/mode") == "idle"; });
  ASSERT_TRUE(Connected(snap)) << snap.dump();

  EXPECT_EQ(first->Stop(), 0);
  first.reset();
  snap = dash.WaitForSnapshot([](const json& s) { return !Connected(s); });
  ASSERT_FALSE(Connected(snap)) << snap.dump();

  // A new aibod, in another mode, behind the same address.
  testing::DaemonOptions second_options = first_options;
  second_options.extra_args.push_back("--mode");
  second_options.extra_args.push_back("teach");
  testing::Daemon second(second_options);
  ASSERT_TRUE(second.ok());
  relay.SetTarget(second.port());
  snap = dash.WaitForSnapshot(
      [](const json& s) { return Connected(s) && At(s, "/status/mode") == "teach"; });
  EXPECT_TRUE(Connected(snap)) << snap.dump();
  EXPECT_EQ(At(snap, "/status/mode"), "teach") << snap.dump();
  std::filesystem::remove_all(dir);
}

// --- the binary ---

int RunDash(const std::vector<std::string>& args, std::string* err) {
  const std::string err_path = std::filesystem::temp_directory_path() /
                               ("aibo-dash-err-" + std::to_string(getpid()));
  std::filesystem::remove(err_path);  // stderr is appended to it
  ChildOptions o;
  o.args = args;
  o.stderr_path = err_path;
  StatusOr<std::unique_ptr<ChildProcess>> dash = ChildProcess::Start(AIBO_DASH_BIN, o);
  if (!dash.ok()) return -1000;
  const int code = (*dash)->Wait();
  std::ifstream in(err_path);
  std::stringstream s;
  s << in.rdbuf();
  *err = s.str();
  std::filesystem::remove(err_path);
  return code;
}

TEST(DashBinaryTest, RefusesARemoteListenAddressAndSaysWhy) {
  std::string err;
  EXPECT_EQ(RunDash({"--listen", "0.0.0.0:0"}, &err), 2);
  EXPECT_NE(err.find("--allow-remote"), std::string::npos) << err;
  EXPECT_EQ(RunDash({"--yard", "wide"}, &err), 2);
  EXPECT_NE(err.find("--yard"), std::string::npos) << err;
  EXPECT_EQ(RunDash({"--token-file", "/nonexistent/tokens"}, &err), 2);
  EXPECT_NE(err.find("/nonexistent/tokens"), std::string::npos) << err;
}

TEST(DashBinaryTest, ServesOnAFreePortAndStopsOnSigterm) {
  const std::string dir = std::filesystem::temp_directory_path() /
                          ("aibo-dash-bin-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  StatusOr<std::unique_ptr<ChildProcess>> dash = UnavailableError("not started");
  const int port = StartDashBinary(AIBO_DASH_BIN, dir, {}, &dash);
  ASSERT_GT(port, 0);
  EXPECT_EQ(Http(port, http::verb::get, "/").status, 200);
  // aibod is not there: the snapshot says so.
  json snap;
  for (int i = 0; i < 100; ++i) {
    snap = Http(port, http::verb::get, "/api/snapshot").Json();
    const json error = At(snap, "/link/error");
    if (error.is_string() && error != "connecting") break;
    std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_EQ(At(snap, "/link/connected"), false) << snap.dump();
  EXPECT_TRUE(At(snap, "/link/error").is_string()) << snap.dump();
  EXPECT_NE(At(snap, "/link/error"), "connecting") << snap.dump();
  (*dash)->Signal(SIGTERM);
  const int code = (*dash)->Wait();
  EXPECT_EQ(code, 0) << "exit code (-signal when killed by one)";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace aibo::dash
