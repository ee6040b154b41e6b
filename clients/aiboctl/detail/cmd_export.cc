// aiboctl export: the experience store, as aibod writes it.
#include <cstdint>
#include <fstream>
#include <ostream>

#include "aibo/v1/control.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"

namespace aibo::aiboctl::detail {

CommandResult CmdExport(Session& s) {
  std::ofstream file;
  std::ostream* out = &s.out();
  if (!s.settings().file.empty()) {
    file.open(s.settings().file, std::ios::binary | std::ios::trunc);
    if (!file) {
      return InvalidArgumentError("export: cannot write '" + s.settings().file + "'");
    }
    out = &file;
  }
  if (!s.Connect()) return kExitServerError;
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx, s.settings().max_time_s);
  v1::ExportRequest req;
  req.set_format(s.settings().format);
  auto reader = stub->Export(&ctx, req);
  v1::ExportChunk chunk;
  uint64_t bytes = 0;
  while (reader->Read(&chunk)) {
    out->write(chunk.data().data(), static_cast<std::streamsize>(chunk.data().size()));
    bytes += chunk.data().size();
  }
  out->flush();
  grpc::Status st = reader->Finish();
  if (!st.ok()) return s.Fail(st, s.settings().max_time_s);
  if (!s.settings().file.empty()) {
    s.err() << "aiboctl export: wrote " << bytes << " bytes to " << s.settings().file
            << '\n';
  }
  return kExitOk;
}

}  // namespace aibo::aiboctl::detail
