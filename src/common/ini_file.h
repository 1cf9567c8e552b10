// A small INI file reader for configuration written by other tools (the HCI benchmark's
// parameters.cfg): "[section]" headers, "key = value" lines, blank lines and whole-line comments
// starting with ';' or '#'. Keys and values are trimmed; a value is the rest of its line as it
// is (no inline comments, no quoting). Keys before any header belong to the section "".
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <string_view>

namespace lf {

class IniFile {
 public:
  // Throws lf::Error naming `name` and the line for a malformed line (neither a header nor
  // key = value, an empty key or section name) or a key given twice in one section.
  static IniFile parse(std::string_view text, std::string name);
  // The file read and parsed; errors name it.
  static IniFile read(const std::filesystem::path& path);

  const std::string& name() const { return name_; }
  bool has(const std::string& section, const std::string& key) const;
  // The value of a key; throws lf::Error naming the file, the section and the key when it is
  // missing.
  const std::string& value(const std::string& section, const std::string& key) const;
  // The value as a finite number or an integer in [lo, hi]; errors name the file and the line.
  double number(const std::string& section, const std::string& key) const;
  long long integer(const std::string& section, const std::string& key, long long lo,
                    long long hi) const;

 private:
  struct Entry {
    std::string value;
    int line = 0;
  };
  const Entry& entry(const std::string& section, const std::string& key) const;

  std::string name_;
  std::map<std::string, std::map<std::string, Entry>> sections_;
};

}  // namespace lf
