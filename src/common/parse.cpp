#include "common/parse.h"

#include <charconv>
#include <cmath>
#include <vector>

#include "common/error.h"

namespace lf {
namespace {

std::vector<std::string_view> split(std::string_view text, char sep) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find(sep, start);
    parts.push_back(text.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return parts;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

double parse_double(std::string_view text) {
  const std::string_view t = trim(text);
  double value = 0;
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
  if (t.empty() || ec != std::errc() || end != t.data() + t.size()) {
    throw Error("'" + std::string(text) + "' is not a number");
  }
  if (!std::isfinite(value)) throw Error("'" + std::string(text) + "' is not finite");
  return value;
}

long long parse_int(std::string_view text, long long lo, long long hi) {
  const std::string_view t = trim(text);
  long long value = 0;
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
  if (t.empty() || ec != std::errc() || end != t.data() + t.size()) {
    throw Error("'" + std::string(text) + "' is not an integer");
  }
  if (value < lo || value > hi) {
    throw Error("'" + std::string(text) + "' is out of range [" + std::to_string(lo) + ", " +
                std::to_string(hi) + "]");
  }
  return value;
}

Size2 parse_size(std::string_view text) {
  const auto parts = split(text, 'x');
  if (parts.size() == 1) {
    const int n = static_cast<int>(parse_int(parts[0], 1, 16384));
    return {n, n};
  }
  if (parts.size() != 2) throw Error("'" + std::string(text) + "' is not a size (N or WxH)");
  return {static_cast<int>(parse_int(parts[0], 1, 16384)),
          static_cast<int>(parse_int(parts[1], 1, 16384))};
}

std::vector<std::string> parse_list(std::string_view text) {
  std::vector<std::string> items;
  for (const std::string_view part : split(text, ',')) {
    const std::string_view item = trim(part);
    if (item.empty())
      throw Error("'" + std::string(text) + "' is not a list (a,b,c) of non-empty items");
    items.emplace_back(item);
  }
  return items;
}

Vec3 parse_vec3(std::string_view text) {
  const auto parts = split(text, ',');
  if (parts.size() != 3) throw Error("'" + std::string(text) + "' is not a vector x,y,z");
  return {parse_double(parts[0]), parse_double(parts[1]), parse_double(parts[2])};
}

std::array<std::uint8_t, 3> parse_rgb(std::string_view text) {
  const std::string_view t = trim(text);
  if (t.size() == 7 && t[0] == '#') {
    std::array<std::uint8_t, 3> rgb{};
    for (int i = 0; i < 3; ++i) {
      unsigned value = 0;
      const char* first = t.data() + 1 + 2 * i;
      const auto [end, ec] = std::from_chars(first, first + 2, value, 16);
      if (ec != std::errc() || end != first + 2)
        throw Error("'" + std::string(text) + "' is not a colour");
      rgb[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(value);
    }
    return rgb;
  }
  const auto parts = split(t, ',');
  if (parts.size() != 3)
    throw Error("'" + std::string(text) + "' is not a colour (r,g,b or #rrggbb)");
  return {static_cast<std::uint8_t>(parse_int(parts[0], 0, 255)),
          static_cast<std::uint8_t>(parse_int(parts[1], 0, 255)),
          static_cast<std::uint8_t>(parse_int(parts[2], 0, 255))};
}

}  // namespace lf
