// aiboctl watch: a live tail of aibod's events.
#include <google/protobuf/util/json_util.h>

#include <cstdint>
#include <string>
#include <string_view>

#include "aibo/v1/events.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"

namespace aibo::aiboctl::detail {
namespace {

std::string_view EventKind(const v1::Event& e) {
  switch (e.kind_case()) {
    case v1::Event::kFrame:
      return "frame";
    case v1::Event::kState:
      return "state";
    case v1::Event::kAction:
      return "action";
    case v1::Event::kReward:
      return "reward";
    case v1::Event::kMode:
      return "mode";
    case v1::Event::kEpisodeEnd:
      return "episode_end";
    case v1::Event::kDreaming:
      return "dreaming";
    case v1::Event::kFault:
      return "fault";
    case v1::Event::kLink:
      return "link";
    case v1::Event::kAmbiguity:
      return "ambiguity";
    default:
      return "unknown";
  }
}

std::string EventText(const v1::Event& e) {
  const google::protobuf::Reflection* r = e.GetReflection();
  const google::protobuf::OneofDescriptor* oneof =
      e.GetDescriptor()->FindOneofByName("kind");
  const google::protobuf::FieldDescriptor* f = r->GetOneofFieldDescriptor(e, oneof);
  return f == nullptr ? "" : r->GetMessage(e, f).ShortDebugString();
}

}  // namespace

CommandResult CmdWatch(Session& s) {
  if (!s.Connect()) return kExitServerError;
  auto stub = v1::Events::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx, s.settings().for_s);
  v1::SubscribeRequest req;
  req.set_skip_frames(!s.settings().with_frames);
  auto reader = stub->Subscribe(&ctx, req);
  google::protobuf::util::JsonPrintOptions jopt;
  jopt.preserve_proto_field_names = true;
  v1::Event e;
  uint64_t n = 0;
  const uint64_t limit = s.settings().count;
  while ((limit == 0 || n < limit) && reader->Read(&e)) {
    ++n;
    if (e.dropped_before() > 0) {
      s.err() << "aiboctl watch: " << e.dropped_before()
              << " events dropped (this client read too slowly)\n";
    }
    if (s.is_json()) {
      std::string line;
      (void)google::protobuf::util::MessageToJsonString(e, &line, jopt);
      s.out() << line << '\n';
    } else {
      s.out() << '#' << e.seq() << ' ' << EventKind(e) << ' ' << EventText(e) << '\n';
    }
    s.out().flush();
  }
  if (limit > 0 && n >= limit) {
    ctx.TryCancel();
    (void)reader->Finish();
    return kExitOk;
  }
  grpc::Status st = reader->Finish();
  // --for elapsing is how a bounded tail ends.
  if (st.ok() || (st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED &&
                  s.settings().for_s > 0)) {
    return kExitOk;
  }
  return s.Fail(st, s.settings().for_s);
}

}  // namespace aibo::aiboctl::detail
