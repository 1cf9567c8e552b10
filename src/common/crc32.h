// CRC-32 (the zlib/PNG polynomial) of byte ranges: the dataset format's checksum.
#pragma once

#include <cstdint>
#include <span>

namespace lf {

std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0);
// The CRC of A followed by B, from crc(A), crc(B) and B's length.
std::uint32_t crc32_combine(std::uint32_t crc_a, std::uint32_t crc_b, std::uint64_t length_b);

}  // namespace lf
