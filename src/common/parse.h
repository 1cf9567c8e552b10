// Parsers for the small value syntaxes command lines and config files use. Each throws lf::Error
// naming the text and the expected form.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/vec3.h"

namespace lf {

struct Size2 {
  int width = 0;
  int height = 0;
};

// "256" (square) or "320x240".
Size2 parse_size(std::string_view text);
// "x,y,z"; every component finite.
Vec3 parse_vec3(std::string_view text);
// A finite double; the whole text must be consumed.
double parse_double(std::string_view text);
// A decimal integer within [lo, hi].
long long parse_int(std::string_view text, long long lo, long long hi);
// "a,b,c": comma-separated items, each trimmed and non-empty.
std::vector<std::string> parse_list(std::string_view text);
// "r,g,b" (0..255 each) or "#rrggbb".
std::array<std::uint8_t, 3> parse_rgb(std::string_view text);

}  // namespace lf
