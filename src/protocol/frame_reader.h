// Frames cut out of a byte stream as it arrives: the one framing of every receiver of the
// protocol (the server's sessions, the client's connections, the benchmark's load client).
// Reads go into space() and are committed with filled(n); next() then hands out each complete
// frame in turn. No sockets, so it is tested and fuzzed with every split and coalescing of a
// stream.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "protocol/messages.h"

namespace lf::protocol {

class FrameReader {
 public:
  // Payloads over `max_payload` are refused (kTooLarge). The buffer starts at `capacity` bytes
  // and grows to hold the largest frame that arrives.
  explicit FrameReader(std::uint32_t max_payload = kMaxPayloadBytes,
                       std::size_t capacity = 64 * 1024);

  // kOk: the next complete frame, its header in `header` and its payload at payload().
  // kNeedMore: read more first. Any other status is a header the stream cannot go on from
  // (`header` holds what it says, for the error reply); the receiver gives up.
  HeaderStatus next(FrameHeader& header);
  // The payload of the frame next() returned last; valid until the next call of space().
  std::span<const std::uint8_t> payload() const { return payload_; }

  // Where the next read goes: the room after the buffered bytes, made by moving them to the
  // front, or by growing the buffer for a frame larger than it.
  std::span<std::uint8_t> space();
  // `n` bytes were read into space().
  void filled(std::size_t n) { end_ += n; }

  // Bytes received and not yet handed out as frames: 0 between frames.
  std::size_t buffered() const { return end_ - begin_; }
  std::size_t capacity() const { return buffer_.size(); }

 private:
  void compact();

  std::uint32_t max_payload_;
  std::vector<std::uint8_t> buffer_;
  std::size_t begin_ = 0, end_ = 0;
  std::size_t pending_ = 0;  // size of the frame being received, once its header is in
  std::span<const std::uint8_t> payload_;
};

}  // namespace lf::protocol
