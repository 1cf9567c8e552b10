#include "protocol/frame_reader.h"

#include <cstring>

namespace lf::protocol {

FrameReader::FrameReader(std::uint32_t max_payload, std::size_t capacity)
    : max_payload_(max_payload), buffer_(std::max(capacity, kHeaderBytes)) {}

HeaderStatus FrameReader::next(FrameHeader& header) {
  const std::span<const std::uint8_t> have(buffer_.data() + begin_, end_ - begin_);
  pending_ = 0;
  const HeaderStatus status = parse_header(have, header, max_payload_);
  if (status != HeaderStatus::kOk) return status;
  const std::size_t size = kHeaderBytes + header.payload_length;
  if (have.size() < size) {
    pending_ = size;
    return HeaderStatus::kNeedMore;
  }
  payload_ = have.subspan(kHeaderBytes, header.payload_length);
  begin_ += size;
  return HeaderStatus::kOk;
}

std::span<std::uint8_t> FrameReader::space() {
  payload_ = {};
  if (begin_ == end_) begin_ = end_ = 0;
  // The frame being received must fit from where it starts; and reads should not shrink to
  // slivers at the buffer's end.
  const std::size_t needed = std::max(pending_, kHeaderBytes);
  const bool cramped = buffer_.size() - end_ < buffer_.size() / 4;
  if (begin_ > 0 && (buffer_.size() - begin_ < needed || cramped)) compact();
  if (needed > buffer_.size()) buffer_.resize(needed);
  return {buffer_.data() + end_, buffer_.size() - end_};
}

void FrameReader::compact() {
  std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
  end_ -= begin_;
  begin_ = 0;
}

}  // namespace lf::protocol
