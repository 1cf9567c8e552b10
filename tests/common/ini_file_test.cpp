#include "common/ini_file.h"

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

std::string parse_error(const std::string& text) {
  try {
    IniFile::parse(text, "p.cfg");
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

TEST_CASE("an INI file: sections, keys, comments, trimmed values, CRLF lines") {
  const IniFile ini = IniFile::parse(
      "\xEF\xBB\xBF; written by a tool\r\n"
      "top = level\n"
      "[intrinsics]\r\n"
      "focal_length_mm = 100\r\n"
      "  sensor_size_mm=35.5  \n"
      "\n"
      "# more\n"
      "[ extrinsics ]\n"
      "name = a = b\n"
      "empty =\n",
      "p.cfg");
  CHECK(ini.value("", "top") == "level");
  CHECK(ini.number("intrinsics", "focal_length_mm") == 100);
  CHECK(ini.number("intrinsics", "sensor_size_mm") == 35.5);
  CHECK(ini.integer("intrinsics", "focal_length_mm", 1, 1000) == 100);
  CHECK(ini.value("extrinsics", "name") == "a = b");
  CHECK(ini.value("extrinsics", "empty").empty());
  CHECK(ini.has("extrinsics", "name"));
  CHECK_FALSE(ini.has("extrinsics", "focal_length_mm"));
  CHECK_FALSE(ini.has("meta", "x"));
}

TEST_CASE("INI errors name the file, the line, the section and the key") {
  CHECK(parse_error("[a]\nx = 1\njust words\n") ==
        "p.cfg:3: 'just words' is neither a [section] nor a key = value line");
  CHECK(parse_error("[a\n") == "p.cfg:1: a section header must end with ']'");
  CHECK(parse_error("[ ]\n") == "p.cfg:1: empty section name");
  CHECK(parse_error("[a]\n = 3\n") == "p.cfg:2: a key = value line without a key");
  CHECK(parse_error("[a]\nx = 1\n\nx = 2\n") == "p.cfg:4: [a] x is given twice (first on line 2)");
  const IniFile ini = IniFile::parse("[a]\nx = 1\ny = many\nn = 12\n", "p.cfg");
  CHECK_THROWS_WITH_AS(ini.value("a", "z"), "p.cfg: [a] has no z", Error);
  CHECK_THROWS_WITH_AS(ini.value("b", "z"), "p.cfg: no section [b] (needed for z)", Error);
  CHECK_THROWS_WITH_AS(ini.number("a", "y"), "p.cfg:3: [a] y: 'many' is not a number", Error);
  CHECK_THROWS_WITH_AS(ini.integer("a", "n", 1, 9),
                       doctest::Contains("p.cfg:4: [a] n: '12' is out of range"), Error);
}

}  // namespace
}  // namespace lf
