#include "clients/aiboctl/detail/session.h"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <string_view>
#include <utility>

#include "aibo/v1/control.grpc.pb.h"
#include "common/grpc_status.h"
#include "common/startup.h"

namespace aibo::aiboctl::detail {
namespace {

using Clock = std::chrono::system_clock;

// "2 s": a deadline as error messages give it.
std::string Seconds(double s) {
  std::ostringstream o;
  o << s << " s";
  return o.str();
}

// `seconds` from now, as a deadline.
Clock::time_point After(double seconds) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(seconds));
}

}  // namespace

StatusOr<Session> Session::Open(const Settings& s, std::string command, std::ostream& out,
                                std::ostream& err,
                                const clients::ResolveOptions& resolve) {
  AIBO_ASSIGN_OR_RETURN(clients::Connection connection,
                        clients::OpenConnection(s.connection, resolve));
  return Session(s, std::move(command), std::move(connection), out, err);
}

Session::Session(const Settings& s, std::string command, clients::Connection connection,
                 std::ostream& out, std::ostream& err)
    : s_(s),
      command_(std::move(command)),
      connection_(std::move(connection)),
      address_(connection_.address()),
      out_(out),
      err_(err) {}

std::shared_ptr<grpc::Channel> Session::channel() {
  if (channel_ != nullptr) return channel_;
  const std::vector<std::string>& all = connection_.addresses();
  for (size_t i = 0; i + 1 < all.size(); ++i) {
    auto ch = connection_.NewChannel(all[i], {});
    if (ch->WaitForConnected(After(std::min(s_.timeout_s, 2.0)))) {
      address_ = all[i];
      return channel_ = ch;
    }
  }
  address_ = all.back();
  return channel_ = connection_.NewChannel(address_, {});
}

void Session::Prepare(grpc::ClientContext* ctx, double seconds) {
  if (seconds > 0) ctx->set_deadline(After(seconds));
  connection_.Authorize(ctx);
}

bool Session::Connect() {
  if (channel()->WaitForConnected(After(s_.timeout_s))) return true;
  // WaitForConnected says only that it failed. A call, which fails at once on
  // a failing channel, carries the transport's reason (a refused client
  // certificate, say), and Fail can name the fix.
  v1::Control::Stub stub(channel());
  grpc::ClientContext ctx;
  Prepare(&ctx, std::min(s_.timeout_s, 2.0));
  v1::StatusReply reply;
  const grpc::Status why = stub.GetStatus(&ctx, {}, &reply);
  Fail(why.error_code() == grpc::StatusCode::UNAVAILABLE
           ? why
           : grpc::Status(grpc::StatusCode::UNAVAILABLE, "could not connect"));
  return false;
}

ExitCode Session::Fail(const grpc::Status& st, double deadline_s) {
  const std::string at = "aibod at " + address_;
  const std::string what = FromGrpcStatus(st).ToString();
  const std::string advice = connection_.Advice(st);
  std::string msg;
  switch (st.error_code()) {
    case grpc::StatusCode::UNAVAILABLE:
      // aibod answers so while it builds its learner (recovering a store).
      if (st.error_message().rfind(kAibodStarting, 0) == 0) {
        msg = at + " is still starting (" + what +
              "). Try again once `aiboctl health` says SERVING.";
        break;
      }
      msg = "cannot reach " + at + " within the " + Seconds(s_.timeout_s) +
            " deadline (" + what + "). " +
            (advice.empty() ? "Is aibod running there? Pass --addr HOST:PORT (or "
                              "unix:/path) or set AIBO_ADDR."
                            : "Note: " + advice + ".");
      break;
    case grpc::StatusCode::CANCELLED:
      // A call that reaches aibod's start-up server as it hands over to the
      // running one, or a server shutting down, is cancelled by gRPC.
      msg = at + " cancelled the call (" + what +
            "), as it does to a call that arrives while it finishes starting or "
            "shuts down. Try again.";
      break;
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      msg = at + " did not answer within the " + Seconds(deadline_s) + " deadline (" +
            what + "). Check that it is running and reachable, or raise --timeout.";
      break;
    case grpc::StatusCode::UNAUTHENTICATED:
      msg = at + " refused the credentials (" + what +
            "). Pass --token-file FILE (or set AIBO_TOKEN_FILE) holding a token "
            "listed in aibod's token file.";
      break;
    case grpc::StatusCode::PERMISSION_DENIED:
      msg = at + " refused the call (" + what +
            "). Use a token of the role named there (changes need an operator "
            "token).";
      break;
    case grpc::StatusCode::UNIMPLEMENTED:
      msg = at + " does not support this yet (" + what +
            "). Upgrade aibod, or use another subcommand.";
      break;
    case grpc::StatusCode::INVALID_ARGUMENT:
      msg = at + " rejected the request (" + what + "). Fix the argument; see aiboctl " +
            command_ + " --help.";
      break;
    case grpc::StatusCode::FAILED_PRECONDITION:
      msg = at + " cannot do this now (" + what + ").";
      break;
    default:
      msg = at + " failed the call (" + what + ").";
      break;
  }
  err_ << "aiboctl " << command_ << ": error: " << msg << '\n';
  return kExitServerError;
}

}  // namespace aibo::aiboctl::detail
