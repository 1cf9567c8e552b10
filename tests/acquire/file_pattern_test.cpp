#include "acquire/file_pattern.h"

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("a pattern maps names to rows, columns and recorded positions") {
  const FileNamePattern stanford("out_{row}_{col}_{y}_{x}.jpg");
  CHECK(stanford.has_positions());
  const auto f = stanford.match("out_03_16_-408.5_1102.75.jpg");
  REQUIRE(f);
  CHECK(f->row == 3);
  CHECK(f->col == 16);
  CHECK(f->y == -408.5);
  CHECK(f->x == 1102.75);
  CHECK(stanford.match("out_03_16_-4e2_.5.jpg")->x == 0.5);
  CHECK(stanford.match("out_+3_16_+1.5_2.jpg")->row == 3);
  CHECK(stanford.match("out_+3_16_+1.5_2.jpg")->y == 1.5);
  // Where a number could end early, the longest one that lets the rest match is taken.
  const FileNamePattern run_on("{row}{col}.png");
  CHECK(run_on.match("1234.png")->row == 123);
  CHECK(run_on.match("1234.png")->col == 4);
  // Only whole names match, literal text exactly (a '.' is not a wildcard).
  CHECK_FALSE(stanford.match("out_03_16_-408.5_1102.75.jpg.bak"));
  CHECK_FALSE(stanford.match("out_03_16_-408.5_1102.75xjpg"));
  CHECK_FALSE(stanford.match("out_03_x_1_2.jpg"));

  const FileNamePattern plain("cam{{{row}}}-{col}.png");
  CHECK_FALSE(plain.has_positions());
  const auto g = plain.match("cam{7}-12.png");
  REQUIRE(g);
  CHECK(g->row == 7);
  CHECK(g->col == 12);
}

TEST_CASE("an {index} pattern numbers views instead of naming rows and columns") {
  const FileNamePattern hci("input_Cam{index}.png");
  CHECK(hci.has_index());
  CHECK_FALSE(hci.has_positions());
  CHECK(hci.match("input_Cam000.png")->index == 0);
  CHECK(hci.match("input_Cam080.png")->index == 80);
  CHECK(hci.match("input_Cam1234.png")->index == 1234);
  CHECK_FALSE(hci.match("input_Cam.png"));
  CHECK_FALSE(FileNamePattern("{row}_{col}.png").has_index());
  CHECK_THROWS_WITH_AS(hci.match("input_Cam-3.png"), doctest::Contains("input_Cam-3.png"), Error);
}

TEST_CASE("bad patterns and out-of-range numbers are errors that say what is wrong") {
  CHECK_THROWS_WITH_AS(FileNamePattern("img_{row}.png"),
                       doctest::Contains("needs both {row} and {col}, or {index}"), Error);
  CHECK_THROWS_WITH_AS(FileNamePattern("img_{index}_{row}.png"),
                       doctest::Contains("has {index} and {row} or {col}"), Error);
  CHECK_THROWS_WITH_AS(FileNamePattern("img_{index}_{index}.png"),
                       doctest::Contains("{index} appears twice"), Error);
  CHECK_THROWS_WITH_AS(FileNamePattern("{row}_{col}_{x}.png"),
                       doctest::Contains("only one of {x} and {y}"), Error);
  CHECK_THROWS_WITH_AS(FileNamePattern("{row}_{col}_{z}.png"),
                       doctest::Contains("unknown placeholder {z}"), Error);
  CHECK_THROWS_WITH_AS(FileNamePattern("{row}_{row}_{col}"),
                       doctest::Contains("{row} appears twice"), Error);
  CHECK_THROWS_WITH_AS(FileNamePattern("{row}_{col"), doctest::Contains("unmatched '{'"), Error);
  CHECK_THROWS_WITH_AS(FileNamePattern("{row}_{col}}"), doctest::Contains("unmatched '}'"), Error);
  const FileNamePattern p("{row}_{col}.png");
  CHECK_THROWS_WITH_AS(p.match("99999999_1.png"), doctest::Contains("99999999_1.png"), Error);
}

}  // namespace
}  // namespace lf
