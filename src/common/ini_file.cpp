#include "common/ini_file.h"

#include "common/error.h"
#include "common/file_io.h"
#include "common/parse.h"

namespace lf {

namespace {

std::string_view trim(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

}  // namespace

IniFile IniFile::parse(std::string_view text, std::string name) {
  IniFile ini;
  ini.name_ = std::move(name);
  // Editors on some systems start a UTF-8 file with a byte order mark.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::string section;
  int number = 0;
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    const std::string_view line = trim(text.substr(0, end));
    text.remove_prefix(end == std::string_view::npos ? text.size() : end + 1);
    ++number;
    const auto fail = [&](const std::string& what) {
      return Error(ini.name_ + ":" + std::to_string(number) + ": " + what);
    };
    if (line.empty() || line[0] == ';' || line[0] == '#') continue;
    if (line[0] == '[') {
      if (line.back() != ']') throw fail("a section header must end with ']'");
      section = std::string(trim(line.substr(1, line.size() - 2)));
      if (section.empty()) throw fail("empty section name");
      ini.sections_[section];
      continue;
    }
    const std::size_t equals = line.find('=');
    if (equals == std::string_view::npos)
      throw fail("'" + std::string(line) + "' is neither a [section] nor a key = value line");
    const std::string key(trim(line.substr(0, equals)));
    if (key.empty()) throw fail("a key = value line without a key");
    auto [it, inserted] = ini.sections_[section].emplace(
        key, Entry{std::string(trim(line.substr(equals + 1))), number});
    if (!inserted) {
      throw fail("[" + section + "] " + key + " is given twice (first on line " +
                 std::to_string(it->second.line) + ")");
    }
  }
  return ini;
}

IniFile IniFile::read(const std::filesystem::path& path) {
  return parse(read_text_file(path), path.string());
}

bool IniFile::has(const std::string& section, const std::string& key) const {
  const auto s = sections_.find(section);
  return s != sections_.end() && s->second.count(key) > 0;
}

const IniFile::Entry& IniFile::entry(const std::string& section, const std::string& key) const {
  const auto s = sections_.find(section);
  if (s == sections_.end())
    throw Error(name_ + ": no section [" + section + "] (needed for " + key + ")");
  const auto e = s->second.find(key);
  if (e == s->second.end()) throw Error(name_ + ": [" + section + "] has no " + key);
  return e->second;
}

const std::string& IniFile::value(const std::string& section, const std::string& key) const {
  return entry(section, key).value;
}

double IniFile::number(const std::string& section, const std::string& key) const {
  const Entry& e = entry(section, key);
  try {
    return parse_double(e.value);
  } catch (const Error& error) {
    throw Error(name_ + ":" + std::to_string(e.line) + ": [" + section + "] " + key + ": " +
                error.what());
  }
}

long long IniFile::integer(const std::string& section, const std::string& key, long long lo,
                           long long hi) const {
  const Entry& e = entry(section, key);
  try {
    return parse_int(e.value, lo, hi);
  } catch (const Error& error) {
    throw Error(name_ + ":" + std::to_string(e.line) + ": [" + section + "] " + key + ": " +
                error.what());
  }
}

}  // namespace lf
