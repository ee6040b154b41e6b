// The aibo-dash binary under floods: pages sending huge WebSocket messages
// (memory bounded while they are open, released after), and connections
// past the process's descriptor limit (turned away with 503, and served again
// once they are gone). Each probe hung or grew the old binary.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/child_process.h"
#include "tests/clients/dash/dash_test_client.h"
#include "tests/rcode_bridge/proc_status.h"

namespace aibo::dash {
namespace {

namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using std::chrono::milliseconds;
using testing::LimitDescriptors;
using testing::LowestFreeFd;
using testing::OpenFds;
using testing::VmRssKib;

class DashFloodTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("aibo-dash-flood-" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    if (dash_.ok() && *dash_) {
      EXPECT_EQ((*dash_)->Stop(), 0);
    }
    std::filesystem::remove_all(dir_);
  }
  int Start(const std::vector<std::string>& extra = {}) {
    return StartDashBinary(AIBO_DASH_BIN, dir_, extra, &dash_);
  }
  pid_t pid() const { return (*dash_)->pid(); }

  std::string dir_;
  StatusOr<std::unique_ptr<ChildProcess>> dash_ = UnavailableError("not started");
};

// A page that opened /ws and sent one message of `bytes` (or as much of it as
// the server took before closing).
class HugeMessagePage {
 public:
  HugeMessagePage(int port, const std::string& message) : ws_(io_) {
    beast::error_code ec;
    ws_.next_layer().connect(
        {asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)}, ec);
    if (!ec) ws_.handshake("127.0.0.1:" + std::to_string(port), "/ws", ec);
    if (!ec) ws_.write(asio::buffer(message), ec);
  }

 private:
  asio::io_context io_;
  websocket::stream<tcp::socket> ws_;
};

TEST_F(DashFloodTest, HugeWebSocketMessagesAreRefusedAndTheirMemoryIsNotKept) {
  const int port = Start();
  ASSERT_GT(port, 0);
  ASSERT_EQ(Http(port, http::verb::get, "/").status, 200);
  const long idle_kib = VmRssKib(pid());
  ASSERT_GT(idle_kib, 0);

  // Each message is under Beast's own 16 MB default, so only a configured
  // limit refuses it; the old binary kept every one, 96 MB in all.
  constexpr int kPages = 12;
  const std::string message(8 * 1024 * 1024, 'x');
  {
    std::vector<std::unique_ptr<HugeMessagePage>> pages;
    for (int i = 0; i < kPages; ++i) {
      pages.push_back(std::make_unique<HugeMessagePage>(port, message));
    }
    const long open_kib = VmRssKib(pid());
    std::cout << "aibo-dash RSS: idle " << idle_kib << " KiB, with " << kPages
              << " pages of 8 MB messages open " << open_kib << " KiB\n";
    EXPECT_LT(open_kib - idle_kib, 32 * 1024) << "the messages were buffered";
  }
  // Gone: memory back within 10% of idle (and a page of slack), and served.
  long after_kib = 0;
  for (int i = 0; i < 50; ++i) {
    after_kib = VmRssKib(pid());
    if (after_kib <= idle_kib * 11 / 10 + 4096) break;
    std::this_thread::sleep_for(milliseconds(100));
  }
  std::cout << "aibo-dash RSS after they closed: " << after_kib << " KiB\n";
  EXPECT_LE(after_kib, idle_kib * 11 / 10 + 4096);
  EXPECT_EQ(Http(port, http::verb::get, "/").status, 200);
}

TEST_F(DashFloodTest, OutOfDescriptorsTurnsConnectionsAwayAndServesAgainAfter) {
  const int port = Start();
  ASSERT_GT(port, 0);
  ASSERT_EQ(Http(port, http::verb::get, "/").status, 200);
  const int fds_before = OpenFds(pid());
  // Room for a few connections (and aibod reconnect attempts), no more.
  ASSERT_TRUE(LimitDescriptors(pid(), static_cast<rlim_t>(LowestFreeFd(pid()) + 6)));

  std::vector<int> flood;
  for (int i = 0; i < 40; ++i) {
    const int fd = ConnectRaw(port);  // the kernel's backlog takes them all
    if (fd >= 0) flood.push_back(fd);
  }
  ASSERT_GT(flood.size(), 20u);
  // The last ones cannot be given a descriptor: they are told so at once
  // instead of hanging (the old accept loop ended at the first EMFILE).
  int turned_away = 0;
  for (size_t i = flood.size() - 10; i < flood.size(); ++i) {
    bool closed = false;
    const std::string reply = ReadUntilClosed(flood[i], milliseconds(10000), &closed);
    if (reply.find("503") != std::string::npos &&
        reply.find("out of file descriptors") != std::string::npos)
      ++turned_away;
  }
  EXPECT_GT(turned_away, 0);
  const auto flood_ends = std::chrono::steady_clock::now();
  for (int fd : flood) ::close(fd);

  // Served again once the flood's descriptors are free (how soon is printed;
  // on a loaded machine it can take more than a second).
  Reply page;
  for (int i = 0; i < 5 && page.status != 200; ++i) {
    page = Http(port, http::verb::get, "/");
    if (page.status != 200) std::this_thread::sleep_for(milliseconds(100));
  }
  const double resumed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - flood_ends)
          .count();
  std::cout << "aibo-dash served again " << resumed_s << " s after the flood ended\n";
  EXPECT_EQ(page.status, 200) << "GET / after the flood";
  // None of the flood's descriptors is kept (aibod reconnect attempts come
  // and go, hence the slack).
  int fds_after = OpenFds(pid());
  for (int i = 0; i < 50 && fds_after > fds_before + 2; ++i) {
    std::this_thread::sleep_for(milliseconds(100));
    fds_after = OpenFds(pid());
  }
  EXPECT_LE(fds_after, fds_before + 2);
}

}  // namespace
}  // namespace aibo::dash
