// The one conversion between aibo::Status and grpc::Status, for every module
// that serves or calls gRPC. The codes are the same numbers (common/status.h),
// so each maps one to one and messages pass through unchanged; a gRPC code
// outside the canonical range becomes UNKNOWN. Pure functions, safe anywhere.
#ifndef AIBO_COMMON_GRPC_STATUS_H_
#define AIBO_COMMON_GRPC_STATUS_H_

#include <grpcpp/support/status.h>

#include <string>

#include "common/status.h"

namespace aibo {

inline grpc::Status ToGrpcStatus(const Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), s.message());
}

inline Status FromGrpcStatus(const grpc::Status& s) {
  if (s.ok()) return Status::Ok();
  const int code = static_cast<int>(s.error_code());
  const bool canonical = code > 0 && code <= static_cast<int>(StatusCode::kUnauthenticated);
  return Status(canonical ? static_cast<StatusCode>(code) : StatusCode::kUnknown,
                s.error_message());
}

// FromGrpcStatus with "what: " before a failure's message, e.g. "GetStatus: ...".
inline Status FromGrpcStatus(const grpc::Status& s, const std::string& what) {
  return FromGrpcStatus(s).WithContext(what);
}

}  // namespace aibo

#endif  // AIBO_COMMON_GRPC_STATUS_H_
