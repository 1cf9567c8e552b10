#include "client/path.h"

#include <cmath>

#include "common/error.h"
#include "common/file_io.h"
#include "testing/testing.h"

namespace lf::client {
namespace {

TEST_CASE("the thesis's recorded path") {
  const Path p = thesis_path();
  REQUIRE(p.points.size() == 11);
  CHECK(p.points.front().view == Vec3{0, 0, 4});
  CHECK(p.points[1].view.x == doctest::Approx(-0.649806));
  CHECK(p.points[1].view.y == doctest::Approx(-0.375056));
  CHECK(p.points.back().view.x == doctest::Approx(-0.920195));
  CHECK(p.points.back().view.y == doctest::Approx(-0.357611));
  for (const PathPoint& q : p.points) CHECK(q.view.z == 4);
}

TEST_CASE("paths round trip through their file format") {
  testing::TempDir dir;
  Path p = generate_path({PathKind::kOrbit, 17});
  p.points[3].look_at = Vec3{0.1, 0.2, -1};
  write_path(dir / "orbit.csv", p);
  const Path back = read_path(dir / "orbit.csv");
  REQUIRE(back.points.size() == 17);
  for (std::size_t i = 0; i < 17; ++i) {
    CHECK(back.points[i].time_s == doctest::Approx(p.points[i].time_s));
    CHECK(back.points[i].view.x == doctest::Approx(p.points[i].view.x));
    CHECK(back.points[i].view.z == doctest::Approx(p.points[i].view.z));
  }
  REQUIRE(back.points[3].look_at.has_value());
  CHECK(back.points[3].look_at->y == doctest::Approx(0.2));
  CHECK_FALSE(back.points[4].look_at.has_value());
}

TEST_CASE("bad path files name the file and line") {
  testing::TempDir dir;
  write_file_atomic(dir / "a.csv", std::string_view("# ok\n0, 0, 0, 4\n0.1, 1, 2\n"));
  CHECK_THROWS_WITH_AS(read_path(dir / "a.csv"), doctest::Contains("a.csv:3: expected 4 fields"),
                       Error);
  write_file_atomic(dir / "b.csv", std::string_view("0, 0, 0, 4\n0.1, x, 0, 4\n"));
  CHECK_THROWS_WITH_AS(read_path(dir / "b.csv"), doctest::Contains("b.csv:2: ' x' is not a number"),
                       Error);
  write_file_atomic(dir / "c.csv", std::string_view("1, 0, 0, 4\n0.5, 0, 0, 4\n"));
  CHECK_THROWS_WITH_AS(read_path(dir / "c.csv"), doctest::Contains("time goes backwards"), Error);
  write_file_atomic(dir / "d.csv", std::string_view("0, 0, 0, -2\n"));
  CHECK_THROWS_WITH_AS(read_path(dir / "d.csv"), doctest::Contains("Vz must be greater than -1"),
                       Error);
  write_file_atomic(dir / "e.csv", std::string_view("# nothing\n"));
  CHECK_THROWS_WITH_AS(read_path(dir / "e.csv"), doctest::Contains("no points"), Error);
}

TEST_CASE("coherent paths move in small steps, random ones jump") {
  const auto max_step = [](const Path& p) {
    double m = 0;
    for (std::size_t i = 1; i < p.points.size(); ++i)
      m = std::max(m, length(p.points[i].view - p.points[i - 1].view));
    return m;
  };
  CHECK(max_step(generate_path({PathKind::kOrbit, 100})) < 0.05);
  CHECK(max_step(generate_path({PathKind::kPan, 100})) < 0.05);
  CHECK(max_step(generate_path({PathKind::kZoom, 100})) < 0.05);
  CHECK(max_step(generate_path({PathKind::kRandom, 100})) > 0.5);
}

TEST_CASE("a path point maps to a viewer on any dataset") {
  SlabGeometry g;  // 16x16, D = 4, grid half extent 1
  const Viewer v = viewer_at(g, {0, {0.5, -0.25, 4}, std::nullopt}, 64, 48);
  CHECK(v.eye.x == doctest::Approx(0.5));
  CHECK(v.eye.y == doctest::Approx(-0.25));
  CHECK(v.eye.z == doctest::Approx(16));
  CHECK(v.look_at == Vec3{0, 0, -4});
  CHECK(v.width == 64);
}

}  // namespace
}  // namespace lf::client
