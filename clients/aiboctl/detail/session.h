// Session: one aiboctl command's connection to aibod: the channel (a unix:
// socket, plain loopback TCP or TLS; clients/common/connection.h), the bearer
// token, the deadlines, where output goes, and how a failed RPC is told to
// the user.
//
// A Session belongs to one Run() call and is used from its thread only. It
// refers to the Settings and the streams it is opened with, which must outlive
// it.
#ifndef AIBO_CLIENTS_AIBOCTL_DETAIL_SESSION_H_
#define AIBO_CLIENTS_AIBOCTL_DETAIL_SESSION_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "clients/aiboctl/aiboctl.h"
#include "clients/aiboctl/detail/settings.h"
#include "clients/common/connection.h"
#include "clients/common/resolve_connection.h"
#include "common/status.h"

namespace aibo::aiboctl::detail {

class Session {
 public:
  // Resolves the connection (flags, `resolve.getenv`, clients.toml) and
  // reads its token and TLS files: NOT_FOUND or INVALID_ARGUMENT naming the
  // file, variable or context that cannot be used. `command` is the
  // subcommand ("mode set") that error messages name.
  static StatusOr<Session> Open(const Settings& s, std::string command, std::ostream& out,
                                std::ostream& err,
                                const clients::ResolveOptions& resolve);

  const Settings& settings() const { return s_; }
  // aibod's address: the one channel() connected to, before that the first.
  const std::string& address() const { return address_; }
  bool is_json() const { return s_.output == "json"; }
  std::ostream& out() { return out_; }
  std::ostream& err() { return err_; }

  // Created on first use, then shared by all of this session's calls. With
  // no address given, the first of the local socket and 127.0.0.1:50051 that
  // connects within --timeout (at most 2 s for all but the last).
  std::shared_ptr<grpc::Channel> channel();

  // A unary call's context: the --timeout deadline and the token.
  void Prepare(grpc::ClientContext* ctx) { Prepare(ctx, s_.timeout_s); }
  // seconds <= 0: no deadline (only for tails that end by --count or Ctrl-C).
  void Prepare(grpc::ClientContext* ctx, double seconds);

  // Waits up to --timeout for aibod. Streams call it first, so that "no server"
  // fails within --timeout whatever the stream's own deadline. On false the
  // failure is already written (as Fail does).
  bool Connect();

  // Writes to err what went wrong and what to do about it, naming the
  // subcommand, the address and, for deadlines, `deadline_s` (default
  // --timeout). Returns kExitServerError.
  ExitCode Fail(const grpc::Status& st) { return Fail(st, s_.timeout_s); }
  ExitCode Fail(const grpc::Status& st, double deadline_s);

  // One unary call of `method` on a stub of this session's channel, with
  // Prepare's deadline and token. True when it succeeded; otherwise the
  // failure is written (as Fail does) and the caller exits kExitServerError.
  template <typename Stub, typename Request, typename Reply>
  bool Call(grpc::Status (Stub::*method)(grpc::ClientContext*, const Request&, Reply*),
            const Request& request, Reply* reply) {
    Stub stub(channel());
    grpc::ClientContext ctx;
    Prepare(&ctx);
    const grpc::Status st = (stub.*method)(&ctx, request, reply);
    if (!st.ok()) Fail(st);
    return st.ok();
  }

  // Writes `j` to out as one compact line.
  void Emit(const nlohmann::json& j) { out_ << j.dump() << '\n'; }

 private:
  Session(const Settings& s, std::string command, clients::Connection connection,
          std::ostream& out, std::ostream& err);

  const Settings& s_;
  std::string command_;
  clients::Connection connection_;
  std::string address_;  // the one in use (or to be tried first)
  std::ostream& out_;
  std::ostream& err_;
  std::shared_ptr<grpc::Channel> channel_;
};

}  // namespace aibo::aiboctl::detail

#endif  // AIBO_CLIENTS_AIBOCTL_DETAIL_SESSION_H_
