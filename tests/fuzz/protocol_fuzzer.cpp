// libFuzzer target for the protocol's framing and decoder: any byte string, read as a stream of
// frames, must never crash, hang or read out of bounds. The stream is cut into frames twice: at
// once, and by a FrameReader fed in chunks of sizes drawn from the input itself (so frames
// split over reads and reads holding several frames are both covered), starting from a buffer
// small enough to be moved and grown; both must give the same frames and the same verdict.
// Every payload that decodes must re-encode to exactly the same bytes (the encoding is
// canonical), and every refusal must say why.
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>
#include <vector>

#include "protocol/frame_reader.h"
#include "protocol/messages.h"

namespace {

using namespace lf::protocol;

constexpr std::uint32_t kMaxPayload = 1u << 20;

struct Cut {
  std::vector<FrameHeader> headers;
  std::vector<std::vector<std::uint8_t>> payloads;
  HeaderStatus end = HeaderStatus::kNeedMore;  // why the cutting stopped
};

bool same(const FrameHeader& a, const FrameHeader& b) {
  return a.version == b.version && a.type == b.type && a.flags == b.flags &&
         a.request_id == b.request_id && a.payload_length == b.payload_length;
}

// The frames of the whole stream at once: the reference.
Cut cut_at_once(std::span<const std::uint8_t> rest) {
  Cut cut;
  while (true) {
    FrameHeader header;
    cut.end = parse_header(rest, header, kMaxPayload);
    if (cut.end != HeaderStatus::kOk) return cut;
    if (rest.size() - kHeaderBytes < header.payload_length) {
      cut.end = HeaderStatus::kNeedMore;
      return cut;
    }
    cut.headers.push_back(header);
    const auto payload = rest.subspan(kHeaderBytes, header.payload_length);
    cut.payloads.emplace_back(payload.begin(), payload.end());
    rest = rest.subspan(kHeaderBytes + header.payload_length);
  }
}

// The frames of the stream fed to a FrameReader in chunks.
Cut cut_in_chunks(std::span<const std::uint8_t> stream, std::uint32_t seed) {
  FrameReader reader(kMaxPayload, 32 + seed % 97);
  Cut cut;
  std::size_t fed = 0;
  std::uint32_t state = seed | 1;
  while (true) {
    FrameHeader header;
    while ((cut.end = reader.next(header)) == HeaderStatus::kOk) {
      cut.headers.push_back(header);
      cut.payloads.emplace_back(reader.payload().begin(), reader.payload().end());
    }
    if (cut.end != HeaderStatus::kNeedMore || fed == stream.size()) return cut;
    state ^= state << 13;  // xorshift32: chunks of 1 to 64 bytes, now and then a large one
    state ^= state >> 17;
    state ^= state << 5;
    const std::size_t want = state % 8 == 0 ? 4096 : 1 + state % 64;
    const std::span<std::uint8_t> space = reader.space();
    if (space.empty()) std::abort();  // a reader must always make room
    const std::size_t n = std::min({want, space.size(), stream.size() - fed});
    std::memcpy(space.data(), stream.data() + fed, n);
    reader.filled(n);
    fed += n;
  }
}

void check_decoding(const FrameHeader& header, std::span<const std::uint8_t> payload) {
  const Decoded decoded = decode_payload(header, payload);
  if (decoded.ok) {
    const std::vector<std::uint8_t> again =
        encode_frame(header.request_id, decoded.message, header.flags);
    if (again.size() != kHeaderBytes + payload.size() ||
        !std::equal(payload.begin(), payload.end(), again.begin() + kHeaderBytes)) {
      std::abort();
    }
  } else if (decoded.what.empty()) {
    std::abort();  // every refusal says why
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> stream(data, size);
  const Cut reference = cut_at_once(stream);
  std::uint32_t seed = 2166136261u;  // FNV-1a of the input: the chunking is deterministic
  for (std::size_t i = 0; i < size; ++i) seed = (seed ^ data[i]) * 16777619u;
  const Cut chunked = cut_in_chunks(stream, seed);
  if (chunked.end != reference.end || chunked.headers.size() != reference.headers.size()) {
    std::abort();
  }
  for (std::size_t i = 0; i < reference.headers.size(); ++i) {
    if (!same(chunked.headers[i], reference.headers[i]) ||
        chunked.payloads[i] != reference.payloads[i]) {
      std::abort();
    }
    check_decoding(reference.headers[i], reference.payloads[i]);
  }
  return 0;
}
