#include "clients/aiboctl/detail/session.h"

#include <chrono>
#include <fstream>
#include <sstream>
#include <string_view>
#include <utility>

#include "clients/common/token_file.h"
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
                                std::ostream& err) {
  std::string token;
  if (!s.token_file.empty()) {
    AIBO_ASSIGN_OR_RETURN(token, clients::ReadTokenFile(s.token_file));
  }
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (s.tls) {
    grpc::SslCredentialsOptions ssl;
    if (!s.ca_file.empty()) {
      std::ifstream in(s.ca_file);
      if (!in) return NotFoundError("cannot read --ca-file '" + s.ca_file + "'");
      std::stringstream pem;
      pem << in.rdbuf();
      ssl.pem_root_certs = pem.str();
    }
    creds = grpc::SslCredentials(ssl);
  } else {
    creds = grpc::InsecureChannelCredentials();
  }
  return Session(s, std::move(command), std::move(token), std::move(creds), out, err);
}

Session::Session(const Settings& s, std::string command, std::string token,
                 std::shared_ptr<grpc::ChannelCredentials> creds, std::ostream& out,
                 std::ostream& err)
    : s_(s),
      command_(std::move(command)),
      token_(std::move(token)),
      creds_(std::move(creds)),
      out_(out),
      err_(err) {}

std::shared_ptr<grpc::Channel> Session::channel() {
  if (channel_ == nullptr) channel_ = grpc::CreateChannel(s_.addr, creds_);
  return channel_;
}

void Session::Prepare(grpc::ClientContext* ctx, double seconds) {
  if (seconds > 0) ctx->set_deadline(After(seconds));
  if (!token_.empty()) ctx->AddMetadata("authorization", "Bearer " + token_);
}

bool Session::Connect() {
  if (channel()->WaitForConnected(After(s_.timeout_s))) return true;
  Fail(grpc::Status(grpc::StatusCode::UNAVAILABLE, "could not connect"));
  return false;
}

ExitCode Session::Fail(const grpc::Status& st, double deadline_s) {
  const std::string at = "aibod at " + s_.addr;
  const std::string what = FromGrpcStatus(st).ToString();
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
            " deadline (" + what +
            "). Is aibod running there? Pass --addr HOST:PORT or set AIBO_ADDR.";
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
