#include "common/parse.h"

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("sizes") {
  CHECK(parse_size("256").width == 256);
  CHECK(parse_size("256").height == 256);
  CHECK(parse_size("320x240").width == 320);
  CHECK(parse_size("320x240").height == 240);
  CHECK_THROWS_WITH_AS(parse_size("0"), doctest::Contains("out of range"), Error);
  CHECK_THROWS_WITH_AS(parse_size("12x"), doctest::Contains("not an integer"), Error);
  CHECK_THROWS_AS(parse_size("1x2x3"), Error);
}

TEST_CASE("vectors reject non-finite and malformed components") {
  const Vec3 v = parse_vec3("-0.649806,-0.375056,4");
  CHECK(v.x == doctest::Approx(-0.649806));
  CHECK(v.z == 4);
  CHECK_THROWS_WITH_AS(parse_vec3("nan,0,1"), doctest::Contains("not finite"), Error);
  CHECK_THROWS_WITH_AS(parse_vec3("inf,0,1"), doctest::Contains("not finite"), Error);
  CHECK_THROWS_WITH_AS(parse_vec3("1,2"), doctest::Contains("x,y,z"), Error);
  CHECK_THROWS_WITH_AS(parse_vec3("1,2,z"), doctest::Contains("not a number"), Error);
}

TEST_CASE("colours") {
  CHECK(parse_rgb("#ff8000") == std::array<std::uint8_t, 3>{255, 128, 0});
  CHECK(parse_rgb("1,2,3") == std::array<std::uint8_t, 3>{1, 2, 3});
  CHECK_THROWS_AS(parse_rgb("256,0,0"), Error);
}

}  // namespace
}  // namespace lf

namespace lf {
namespace {

TEST_CASE("lists") {
  CHECK(parse_list("128, 256,512") == std::vector<std::string>{"128", "256", "512"});
  CHECK(parse_list("nearest") == std::vector<std::string>{"nearest"});
  CHECK_THROWS_WITH_AS(parse_list("a,,b"), doctest::Contains("is not a list"), Error);
  CHECK_THROWS_WITH_AS(parse_list(""), doctest::Contains("is not a list"), Error);
}

}  // namespace
}  // namespace lf
