// libFuzzer target for the protocol decoder: any byte string, read as a sequence of frames the
// way a server reads a connection, must never crash, hang or read out of bounds; every payload
// that decodes must re-encode to exactly the same bytes (the encoding is canonical), and every
// refusal must say why.
#include <cstdint>
#include <algorithm>
#include <cstdlib>
#include <span>

#include "protocol/messages.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lf::protocol;
  std::span<const std::uint8_t> rest(data, size);
  while (!rest.empty()) {
    FrameHeader header;
    if (parse_header(rest, header, 1u << 20) != HeaderStatus::kOk) return 0;
    if (rest.size() - kHeaderBytes < header.payload_length) return 0;
    const auto payload = rest.subspan(kHeaderBytes, header.payload_length);
    const Decoded decoded = decode_payload(header, payload);
    if (decoded.ok) {
      const std::vector<std::uint8_t> again = encode_frame(header.request_id, decoded.message);
      if (again.size() != kHeaderBytes + payload.size() ||
          !std::equal(payload.begin(), payload.end(), again.begin() + kHeaderBytes)) {
        std::abort();
      }
    } else if (decoded.what.empty()) {
      std::abort();  // every refusal says why
    }
    rest = rest.subspan(kHeaderBytes + header.payload_length);
  }
  return 0;
}
