#include "acquire/file_pattern.h"

#include "common/error.h"
#include "common/parse.h"

namespace lf {

namespace {

bool digits(std::string_view s, std::size_t& i) {
  const std::size_t start = i;
  while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
  return i > start;
}

// [+-]?[0-9]+
bool is_integer(std::string_view s) {
  std::size_t i = (!s.empty() && (s[0] == '+' || s[0] == '-')) ? 1 : 0;
  return digits(s, i) && i == s.size();
}

// [+-]?([0-9]+.?[0-9]*|.[0-9]+)([eE][+-]?[0-9]+)?
bool is_number(std::string_view s) {
  std::size_t i = (!s.empty() && (s[0] == '+' || s[0] == '-')) ? 1 : 0;
  if (digits(s, i)) {
    if (i < s.size() && s[i] == '.') {
      ++i;
      digits(s, i);
    }
  } else if (i < s.size() && s[i] == '.') {
    ++i;
    if (!digits(s, i)) return false;
  } else {
    return false;
  }
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    if (!digits(s, i)) return false;
  }
  return i == s.size();
}

}  // namespace

FileNamePattern::FileNamePattern(std::string pattern) : text_(std::move(pattern)) {
  const auto fail = [&](const std::string& what) {
    return Error("file name pattern '" + text_ + "': " + what);
  };
  bool seen[6] = {};
  std::string literal;
  const auto flush = [&] {
    if (!literal.empty()) segments_.push_back({Field::kLiteral, literal});
    literal.clear();
  };
  for (std::size_t i = 0; i < text_.size(); ++i) {
    const char c = text_[i];
    if (c == '}') {
      if (i + 1 < text_.size() && text_[i + 1] == '}') {
        literal += '}';
        ++i;
        continue;
      }
      throw fail("unmatched '}' (write '}}' for a literal brace)");
    }
    if (c != '{') {
      literal += c;
      continue;
    }
    if (i + 1 < text_.size() && text_[i + 1] == '{') {
      literal += '{';
      ++i;
      continue;
    }
    const std::size_t close = text_.find('}', i);
    if (close == std::string::npos) throw fail("unmatched '{'");
    const std::string name = text_.substr(i + 1, close - i - 1);
    const Field field = name == "row"     ? Field::kRow
                        : name == "col"   ? Field::kCol
                        : name == "x"     ? Field::kX
                        : name == "y"     ? Field::kY
                        : name == "index" ? Field::kIndex
                                          : Field::kLiteral;
    if (field == Field::kLiteral)
      throw fail("unknown placeholder {" + name + "} (use {row}, {col}, {index}, {x}, {y})");
    if (seen[static_cast<int>(field)]) throw fail("{" + name + "} appears twice");
    seen[static_cast<int>(field)] = true;
    flush();
    segments_.push_back({field, ""});
    i = close;
  }
  flush();
  const bool row = seen[static_cast<int>(Field::kRow)], col = seen[static_cast<int>(Field::kCol)];
  index_ = seen[static_cast<int>(Field::kIndex)];
  if (index_ && (row || col))
    throw fail("has {index} and {row} or {col}: a view is numbered either way, not both");
  if (!index_ && !(row && col)) throw fail("needs both {row} and {col}, or {index}");
  if (seen[static_cast<int>(Field::kX)] != seen[static_cast<int>(Field::kY)])
    throw fail("has only one of {x} and {y}");
  positions_ = seen[static_cast<int>(Field::kX)];
}

bool FileNamePattern::match_from(std::string_view name, std::size_t segment,
                                 std::vector<std::string_view>& values) const {
  if (segment == segments_.size()) return name.empty();
  const Segment& s = segments_[segment];
  if (s.field == Field::kLiteral) {
    return name.substr(0, s.literal.size()) == s.literal &&
           match_from(name.substr(s.literal.size()), segment + 1, values);
  }
  const bool integer = s.field == Field::kRow || s.field == Field::kCol || s.field == Field::kIndex;
  for (std::size_t length = name.size(); length > 0; --length) {
    const std::string_view token = name.substr(0, length);
    if (!(integer ? is_integer(token) : is_number(token))) continue;
    values[static_cast<std::size_t>(s.field)] = token;
    if (match_from(name.substr(length), segment + 1, values)) return true;
  }
  return false;
}

std::optional<FileNameFields> FileNamePattern::match(std::string_view file_name) const {
  std::vector<std::string_view> values(6);
  if (!match_from(file_name, 0, values)) return std::nullopt;
  // The parsers take no explicit plus sign.
  for (std::string_view& v : values) {
    if (!v.empty() && v[0] == '+') v.remove_prefix(1);
  }
  try {
    FileNameFields f;
    if (index_) {
      f.index = static_cast<int>(
          parse_int(values[static_cast<std::size_t>(Field::kIndex)], 0, 1000000000));
    } else {
      f.row = static_cast<int>(
          parse_int(values[static_cast<std::size_t>(Field::kRow)], -1000000, 1000000));
      f.col = static_cast<int>(
          parse_int(values[static_cast<std::size_t>(Field::kCol)], -1000000, 1000000));
    }
    if (positions_) {
      f.x = parse_double(values[static_cast<std::size_t>(Field::kX)]);
      f.y = parse_double(values[static_cast<std::size_t>(Field::kY)]);
    }
    return f;
  } catch (const Error& e) {
    throw Error(std::string(file_name) + ": " + e.what());
  }
}

}  // namespace lf
