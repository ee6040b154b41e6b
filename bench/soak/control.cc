#include "bench/soak/control.h"

#include <chrono>

namespace aibo::soak {

grpc::Status SetMode(v1::Control::Stub* control, const std::string& mode) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::SetModeRequest req;
  req.set_mode(mode);
  v1::ModeReply reply;
  return control->SetMode(&ctx, req, &reply);
}

std::string Dream(v1::Control::Stub* control, bool* installed) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  v1::StartDreamingRequest req;
  req.set_threads(1);  // the machine is shared; one core for the dream
  auto reader = control->StartDreaming(&ctx, req);
  v1::DreamProgress p;
  v1::DreamProgress last;
  while (reader->Read(&p)) last = p;
  const grpc::Status s = reader->Finish();
  *installed = s.ok() && last.done() && last.installed();
  if (!s.ok()) return "refused: " + s.error_message();
  return last.phase() + ", " + std::to_string(last.episodes()) + " episodes, " +
         std::to_string(last.transitions()) + " transitions" +
         (last.message().empty() ? "" : ": " + last.message());
}

v1::StatusReply LearnerStatus(v1::Control::Stub* control) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::StatusReply reply;
  (void)control->GetStatus(&ctx, v1::GetStatusRequest(), &reply);
  return reply;
}

// deploy/aibod.toml with its learner's memory_length set to `m` (a small

}  // namespace aibo::soak
