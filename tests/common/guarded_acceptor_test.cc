// The accept loop against real sockets, TCP and Unix: connections reach the
// callback; with this process out of descriptors (its soft limit lowered and
// filled with /dev/null) a connection is told `farewell` and closed, the
// loop goes on, and once descriptors are free again connections reach the
// callback again. A second listener on a bound port fails naming it.
#include "common/guarded_acceptor.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

namespace aibo {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using local = asio::local::stream_protocol;

// Reads what the peer sends until it closes (or 10 s pass).
std::string ReadToEnd(int fd) {
  timeval wait{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
  std::string out;
  char buf[256];
  for (;;) {
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) return out;
    out.append(buf, static_cast<size_t>(n));
  }
}

// A client socket connected to `addr`; -1 when it cannot connect.
template <typename Addr>
int Connect(int fd, const Addr& addr) {
  if (connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

// Holds every descriptor this process has left (below a soft limit lowered
// for the test) until Release.
class Exhaustion {
 public:
  Exhaustion() {
    getrlimit(RLIMIT_NOFILE, &saved_);
    rlimit low = saved_;
    low.rlim_cur = 256;
    setrlimit(RLIMIT_NOFILE, &low);
    for (;;) {
      const int fd = open("/dev/null", O_RDONLY | O_CLOEXEC);
      if (fd < 0) break;
      held_.push_back(fd);
    }
  }
  ~Exhaustion() { Release(); }
  void Release() {
    for (int fd : held_) close(fd);
    held_.clear();
    setrlimit(RLIMIT_NOFILE, &saved_);
  }

 private:
  rlimit saved_{};
  std::vector<int> held_;
};

TEST(GuardedAcceptorTest, OutOfDescriptorsAConnectionIsToldAndTheLoopServesAgain) {
  asio::io_context io;
  std::atomic<int> accepted{0};
  std::atomic<uint64_t> shed{0};
  GuardedAcceptorOptions o;
  o.name = "test";
  o.farewell = "busy\n";
  o.retry = std::chrono::milliseconds(20);
  o.shed = &shed;
  GuardedAcceptor acceptor(io, o, [&](tcp::socket socket, int) {
    ++accepted;
    (void)asio::write(socket, asio::buffer(std::string("hello\n")));
  });
  ASSERT_TRUE(
      acceptor
          .Listen(tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0), "127.0.0.1:0")
          .ok());
  acceptor.Start();
  std::thread loop([&] { io.run(); });
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(acceptor.local_endpoint().port());
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);

  const int first = Connect(socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0), addr);
  ASSERT_GE(first, 0);
  EXPECT_EQ(ReadToEnd(first), "hello\n");
  close(first);

  // The client's socket is made before the descriptors run out; accept finds none.
  const int starved_fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(starved_fd, 0);
  Exhaustion exhaustion;
  const int starved = Connect(starved_fd, addr);
  ASSERT_GE(starved, 0);
  EXPECT_EQ(ReadToEnd(starved), "busy\n");
  exhaustion.Release();
  close(starved);
  EXPECT_GE(shed.load(), 1u);

  const int again = Connect(socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0), addr);
  ASSERT_GE(again, 0);
  EXPECT_EQ(ReadToEnd(again), "hello\n");
  close(again);
  EXPECT_EQ(accepted.load(), 2);

  asio::post(io, [&] { acceptor.Close(); });
  loop.join();
}

TEST(GuardedAcceptorTest, ASecondListenerOnABoundPortFailsNamingIt) {
  asio::io_context io;
  GuardedAcceptorOptions o;
  o.name = "listen";
  GuardedAcceptor first(io, o, [](tcp::socket, int) {});
  ASSERT_TRUE(
      first.Listen(tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0), "127.0.0.1:0")
          .ok());
  const unsigned short port = first.local_endpoint().port();
  GuardedAcceptor second(io, o, [](tcp::socket, int) {});
  const Status s = second.Listen(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port),
                                 "127.0.0.1:" + std::to_string(port));
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("port " + std::to_string(port)), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("in use"), std::string::npos) << s.message();
}

TEST(GuardedAcceptorTest, AUnixSocketIsAcceptedAndBeforeListenRunsFirst) {
  char tmpl[] = "/tmp/guarded-acceptor-XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string path = std::string(tmpl) + "/s.sock";
  asio::io_context io;
  std::atomic<int> accepted{0};
  LocalGuardedAcceptor acceptor(io, {}, [&](local::socket socket, int) {
    ++accepted;
    (void)asio::write(socket, asio::buffer(std::string("hi\n")));
  });
  bool ran = false;
  ASSERT_TRUE(acceptor
                  .Listen(local::endpoint(path), path,
                          [&] {
                            ran = true;
                            return Status::Ok();
                          })
                  .ok());
  EXPECT_TRUE(ran);
  acceptor.Start();
  std::thread loop([&] { io.run(); });
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path.c_str());
  const int fd = Connect(socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0), addr);
  ASSERT_GE(fd, 0);
  EXPECT_EQ(ReadToEnd(fd), "hi\n");
  close(fd);
  EXPECT_EQ(accepted.load(), 1);
  asio::post(io, [&] { acceptor.Close(); });
  loop.join();

  // A refusal before listening closes the socket again: nobody can connect.
  LocalGuardedAcceptor refused(io, {}, [](local::socket, int) {});
  const std::string other = std::string(tmpl) + "/t.sock";
  EXPECT_EQ(refused
                .Listen(local::endpoint(other), other,
                        [] { return FailedPreconditionError("no"); })
                .code(),
            StatusCode::kFailedPrecondition);
  unlink(path.c_str());
  unlink(other.c_str());
  rmdir(tmpl);
}

}  // namespace
}  // namespace aibo
