// The decoders of what a log record carries (storage/record_payload.h, the
// kind names of storage/log_record.h, the snapshot anchors of
// storage/detail/schema.h), each given the same bytes: they refuse or decode,
// and what decodes encodes to text that decodes to the same value.
#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>

#include "fuzz/fuzz_check.h"
#include "storage/detail/schema.h"
#include "storage/log_record.h"
#include "storage/record_payload.h"

using aibo::fuzz::Check;
namespace storage = aibo::storage;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = aibo::fuzz::AsText(data, size);

  if (auto params = storage::DecodeLiveParams(text); params.ok()) {
    const std::string encoded = storage::EncodeLiveParams(*params);
    auto back = storage::DecodeLiveParams(encoded);
    Check(back.ok(), "encoded live params do not decode: " + back.status().ToString());
    Check(storage::EncodeLiveParams(*back) == encoded, "live params do not read back");
  }

  if (auto dream = storage::DecodeDreamOptions(text); dream.ok()) {
    const std::string encoded = storage::EncodeDreamOptions(*dream);
    auto back = storage::DecodeDreamOptions(encoded);
    Check(back.ok(), "encoded dream options do not decode: " + back.status().ToString());
    Check(storage::EncodeDreamOptions(*back) == encoded,
          "dream options do not read back");
  }

  if (auto kind = storage::RecordKindFromName(text); kind.ok()) {
    Check(storage::RecordKindName(*kind) == text, "a record kind's name differs");
  }

  const std::unordered_map<uint64_t, uint64_t> anchors =
      storage::detail::DecodeAnchors(text);
  Check(
      storage::detail::DecodeAnchors(storage::detail::EncodeAnchors(anchors)) == anchors,
      "anchors do not read back");
  return 0;
}
