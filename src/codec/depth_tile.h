// Depth tiles as depth.pack stores them and IMAGE sends them, "f32-shuffle-deflate"
// (docs/dataset-format.md, "Depth maps"): a tile's values, its rows top to bottom, as
// little-endian IEEE float32, byte-shuffled (every value's first byte, then every second byte, ...)
// and deflated with zlib. Lossless, bit for bit. The shuffle puts the exponent bytes, nearly
// equal across a surface, side by side, where deflate finds them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace lf {

inline constexpr const char* kDepthEncoding = "f32-shuffle-deflate";

// The stored bytes of the width x height values at `values`, rows `pitch` floats apart.
std::vector<std::uint8_t> encode_depth_tile(const float* values, int width, int height,
                                            std::size_t pitch);

// Inflates a stored tile into width x height values at `out`, rows `pitch` floats apart. Throws
// lf::Error saying what is wrong ("does not inflate ...", "inflates to ...") when the bytes are not
// one deflate stream of exactly that many values.
void decode_depth_tile(std::span<const std::uint8_t> bytes, int width, int height, float* out,
                       std::size_t pitch);

// The structure check of a stored tile at open: a zlib stream header. Throws lf::Error.
void check_depth_tile_header(std::span<const std::uint8_t> bytes);

}  // namespace lf
