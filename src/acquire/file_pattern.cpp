#include "acquire/file_pattern.h"

#include "common/error.h"
#include "common/parse.h"

namespace lf {

namespace {

constexpr const char* kInteger = "([+-]?[0-9]+)";
constexpr const char* kNumber = "([+-]?(?:[0-9]+\\.?[0-9]*|\\.[0-9]+)(?:[eE][+-]?[0-9]+)?)";

std::string escaped(char c) {
  static const std::string special = "\\^$.|?*+()[]{}";
  return special.find(c) == std::string::npos ? std::string(1, c) : std::string("\\") + c;
}

}  // namespace

FileNamePattern::FileNamePattern(std::string pattern) : text_(std::move(pattern)) {
  const auto fail = [&](const std::string& what) { return Error("file name pattern '" + text_ + "': " + what); };
  std::string regex;
  int groups = 0;
  for (std::size_t i = 0; i < text_.size(); ++i) {
    const char c = text_[i];
    if (c == '}') {
      if (i + 1 < text_.size() && text_[i + 1] == '}') {
        regex += "\\}";
        ++i;
        continue;
      }
      throw fail("unmatched '}' (write '}}' for a literal brace)");
    }
    if (c != '{') {
      regex += escaped(c);
      continue;
    }
    if (i + 1 < text_.size() && text_[i + 1] == '{') {
      regex += "\\{";
      ++i;
      continue;
    }
    const std::size_t close = text_.find('}', i);
    if (close == std::string::npos) throw fail("unmatched '{'");
    const std::string name = text_.substr(i + 1, close - i - 1);
    int* group = name == "row" ? &row_group_ : name == "col" ? &col_group_ : name == "x" ? &x_group_ : name == "y" ? &y_group_ : nullptr;
    if (group == nullptr) throw fail("unknown placeholder {" + name + "} (use {row}, {col}, {x}, {y})");
    if (*group != 0) throw fail("{" + name + "} appears twice");
    *group = ++groups;
    regex += (name == "row" || name == "col") ? kInteger : kNumber;
    i = close;
  }
  if (row_group_ == 0 || col_group_ == 0) throw fail("needs both {row} and {col}");
  if ((x_group_ == 0) != (y_group_ == 0)) throw fail("has only one of {x} and {y}");
  regex_ = std::regex(regex, std::regex::ECMAScript);
}

std::optional<FileNameFields> FileNamePattern::match(std::string_view file_name) const {
  std::match_results<std::string_view::const_iterator> m;
  if (!std::regex_match(file_name.begin(), file_name.end(), m, regex_)) return std::nullopt;
  const auto group = [&](int g) { return std::string_view(&*m[g].first, static_cast<std::size_t>(m[g].length())); };
  try {
    FileNameFields f;
    f.row = static_cast<int>(parse_int(group(row_group_), -1000000, 1000000));
    f.col = static_cast<int>(parse_int(group(col_group_), -1000000, 1000000));
    if (x_group_ > 0) {
      f.x = parse_double(group(x_group_));
      f.y = parse_double(group(y_group_));
    }
    return f;
  } catch (const Error& e) {
    throw Error(std::string(file_name) + ": " + e.what());
  }
}

}  // namespace lf
