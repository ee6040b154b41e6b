#include "common/grpc_status.h"

#include <gtest/gtest.h>

namespace aibo {
namespace {

TEST(GrpcStatusTest, EveryCanonicalCodeRoundTripsWithItsMessage) {
  for (int c = 1; c <= static_cast<int>(StatusCode::kUnauthenticated); ++c) {
    const Status s(static_cast<StatusCode>(c), "why " + std::to_string(c));
    const grpc::Status g = ToGrpcStatus(s);
    EXPECT_EQ(static_cast<int>(g.error_code()), c);
    EXPECT_EQ(g.error_message(), s.message());
    EXPECT_EQ(FromGrpcStatus(g), s);
  }
}

TEST(GrpcStatusTest, OkMapsToOk) {
  EXPECT_TRUE(ToGrpcStatus(Status::Ok()).ok());
  EXPECT_TRUE(FromGrpcStatus(grpc::Status::OK).ok());
  EXPECT_TRUE(FromGrpcStatus(grpc::Status::OK, "GetStatus").ok());
}

TEST(GrpcStatusTest, ANonCanonicalCodeBecomesUnknown) {
  // grpc::StatusCode's enumerators run from -1 to 16, so its values are -32..31:
  // a code outside those cannot even be made without undefined behaviour.
  for (const int code : {17, 31, -1, -32}) {
    const Status s =
        FromGrpcStatus(grpc::Status(static_cast<grpc::StatusCode>(code), "odd"));
    EXPECT_EQ(s.code(), StatusCode::kUnknown) << code;
    EXPECT_EQ(s.message(), "odd");
  }
}

TEST(GrpcStatusTest, WhatPrefixesAFailure) {
  const Status s =
      FromGrpcStatus(grpc::Status(grpc::StatusCode::UNAVAILABLE, "down"), "GetStatus");
  EXPECT_EQ(s, UnavailableError("GetStatus: down"));
}

}  // namespace
}  // namespace aibo
