// Internal to src/dataset: the byte layout of images.pack (docs/dataset-format.md).
#pragma once

#include <cstdint>
#include <cstring>

namespace lf::detail {

inline constexpr char kPackMagic[8] = {'L', 'F', 'P', 'A', 'C', 'K', '0', '1'};
inline constexpr std::uint32_t kPackVersion = 1;
inline constexpr std::size_t kPackHeaderBytes = 32;  // before the offset table
inline constexpr std::size_t kPackEntryBytes = 16;   // u64 offset, u32 size, u32 crc32
inline constexpr std::size_t kPackDataAlignment = 64;

inline std::uint64_t pack_data_start(std::uint64_t entries) {
  const std::uint64_t end = kPackHeaderBytes + kPackEntryBytes * entries;
  return (end + kPackDataAlignment - 1) / kPackDataAlignment * kPackDataAlignment;
}

inline void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void put_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline std::uint64_t get_u64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace lf::detail
