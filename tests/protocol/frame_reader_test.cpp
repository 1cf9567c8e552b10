#include "protocol/frame_reader.h"

#include <cstring>

#include "sample_messages.h"
#include "testing/testing.h"

namespace lf::protocol {
namespace {

// Feeds `stream` to `reader` in chunks of `chunk` bytes; returns the frames in order, re-encoded
// from their headers and payloads, and the last status.
struct Received {
  std::vector<std::vector<std::uint8_t>> frames;
  HeaderStatus end = HeaderStatus::kNeedMore;
};

Received feed(FrameReader& reader, std::span<const std::uint8_t> stream, std::size_t chunk) {
  Received out;
  std::size_t fed = 0;
  while (true) {
    FrameHeader header;
    while ((out.end = reader.next(header)) == HeaderStatus::kOk) {
      std::vector<std::uint8_t> frame;
      append_header(frame, header.type, header.request_id, header.payload_length, header.flags);
      frame.insert(frame.end(), reader.payload().begin(), reader.payload().end());
      out.frames.push_back(std::move(frame));
    }
    if (out.end != HeaderStatus::kNeedMore || fed == stream.size()) return out;
    const std::span<std::uint8_t> space = reader.space();
    REQUIRE_FALSE(space.empty());
    const std::size_t n = std::min({chunk, space.size(), stream.size() - fed});
    std::memcpy(space.data(), stream.data() + fed, n);
    reader.filled(n);
    fed += n;
  }
}

std::vector<std::vector<std::uint8_t>> every_frame() {
  std::vector<std::vector<std::uint8_t>> frames;
  std::uint32_t id = 1;
  for (const Message& m : every_message()) frames.push_back(encode_frame(id++, m, 3));
  return frames;
}

std::vector<std::uint8_t> joined(const std::vector<std::vector<std::uint8_t>>& frames) {
  std::vector<std::uint8_t> stream;
  for (const auto& f : frames) stream.insert(stream.end(), f.begin(), f.end());
  return stream;
}

TEST_CASE("frames come out whole and in order however the stream is split") {
  const auto frames = every_frame();
  const auto stream = joined(frames);
  for (const std::size_t chunk : {std::size_t{1}, std::size_t{2}, std::size_t{7}, std::size_t{16},
                                  std::size_t{17}, std::size_t{100}, stream.size()}) {
    CAPTURE(chunk);
    FrameReader reader(kMaxPayloadBytes, 64);  // small: the buffer moves its bytes and grows
    const Received got = feed(reader, stream, chunk);
    CHECK(got.end == HeaderStatus::kNeedMore);
    CHECK(got.frames == frames);
    CHECK(reader.buffered() == 0);
  }
}

TEST_CASE("buffered counts the bytes of a frame not yet complete") {
  const auto frame = encode_frame(9, Ping{42});
  FrameReader reader;
  const Received first = feed(reader, std::span(frame).first(20), 20);
  CHECK(first.frames.empty());
  CHECK(reader.buffered() == 20);
  const Received rest = feed(reader, std::span(frame).subspan(20), 64);
  REQUIRE(rest.frames.size() == 1);
  CHECK(rest.frames[0] == frame);
  CHECK(reader.buffered() == 0);
}

TEST_CASE("a frame larger than the buffer grows it to exactly what it needs") {
  std::vector<std::uint8_t> data(5000, 7);
  const auto frame = encode_frame(1, ImageData{.rect = {0, 0, 1, 1}, .data = data});
  FrameReader reader(kMaxPayloadBytes, 100);
  const Received got = feed(reader, frame, 333);
  REQUIRE(got.frames.size() == 1);
  CHECK(got.frames[0] == frame);
  CHECK(reader.capacity() == frame.size());
}

TEST_CASE("bad headers stop the stream with what the header said") {
  auto too_large = encode_frame(5, Ping{1});
  FrameReader reader(4);  // payloads up to 4 bytes: PING's 8 are too many
  FrameHeader header;
  const std::span<std::uint8_t> space = reader.space();
  std::memcpy(space.data(), too_large.data(), too_large.size());
  reader.filled(too_large.size());
  CHECK(reader.next(header) == HeaderStatus::kTooLarge);
  CHECK(header.request_id == 5);
  CHECK(header.payload_length == 8);

  FrameReader magic;
  const std::uint8_t bad[] = {'L', 'F', 'X'};
  CHECK(feed(magic, bad, 1).end == HeaderStatus::kBadMagic);  // known from the third byte
}

}  // namespace
}  // namespace lf::protocol
