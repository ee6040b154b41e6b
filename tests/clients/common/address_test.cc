// Which addresses a client may reach without TLS.
#include "clients/common/address.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace aibo::clients {
namespace {

using ::testing::HasSubstr;

TEST(AddressTest, ClassifiesSocketsLoopbackAndRemote) {
  EXPECT_EQ(*ClassifyAddress("unix:/run/aibod/aibod.sock"), AddressKind::kUnixSocket);
  EXPECT_EQ(*ClassifyAddress("unix:///run/aibod/aibod.sock"), AddressKind::kUnixSocket);
  EXPECT_EQ(UnixSocketPath("unix:///run/x.sock"), "/run/x.sock");
  EXPECT_EQ(UnixSocketPath("unix:/run/x.sock"), "/run/x.sock");
  EXPECT_EQ(UnixSocketPath("127.0.0.1:1"), "");
  for (const char* a : {"127.0.0.1:50051", "127.9.8.7:1", "localhost:50051",
                        "[::1]:50051", "dns:///localhost:50051", "ipv4:127.0.0.1:7"}) {
    EXPECT_EQ(*ClassifyAddress(a), AddressKind::kLoopbackTcp) << a;
    EXPECT_TRUE(CheckPlainAllowed(a).ok()) << a;
  }
  for (const char* a : {"10.0.0.5:50051", "lab-pc.example.org:50051", "[2001:db8::1]:1",
                        "128.0.0.1:50051", "localhost.example.org:1"}) {
    EXPECT_EQ(*ClassifyAddress(a), AddressKind::kRemoteTcp) << a;
  }
}

TEST(AddressTest, PlainTcpOffLoopbackSaysTlsIsRequired) {
  const Status s = CheckPlainAllowed("10.0.0.5:50051");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("10.0.0.5:50051"));
  EXPECT_THAT(s.message(), HasSubstr("TLS is required"));
  EXPECT_THAT(s.message(), HasSubstr("--tls"));
}

TEST(AddressTest, MalformedAddressesAreNamedAndQuotedShort) {
  for (const char* a :
       {"127.0.0.1", "127.0.0.1:", ":50051", "host:port", "unix:", "[::1", "h:99999"}) {
    const StatusOr<AddressKind> k = ClassifyAddress(a);
    ASSERT_FALSE(k.ok()) << a;
    EXPECT_EQ(k.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(k.status().message(), HasSubstr("host:port")) << a;
  }
  const std::string huge(1000, 'x');
  const StatusOr<AddressKind> k = ClassifyAddress(huge);
  ASSERT_FALSE(k.ok());
  EXPECT_LT(k.status().message().size(), 300u);
}

}  // namespace
}  // namespace aibo::clients
