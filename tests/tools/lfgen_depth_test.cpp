// lfgen depth run as a user runs it: a synthetic dataset's depth estimated and stored with its
// images, the images copied byte for byte, provenance saying how; refusals of a dataset that has
// depth already, of bad options, and of a part.
#include <cmath>

#include "dataset/dataset.h"
#include "testing/testing.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

std::string quote(const fs::path& p) {
  return "'" + p.string() + "'";
}

TEST_CASE("lfgen depth stores estimated depth maps beside the dataset's images, byte for byte") {
  testing::TempDir dir;
  const std::string lfgen = testing::program("lfgen");
  // Without exact depth (--no-depth) so that it has none to start with.
  auto r =
      testing::run_command(lfgen + " synth --quiet --cameras 4x4 --size 48 --primitives 30 " +
                           "--tile-size 16 --samples 1 --no-depth --output " + quote(dir / "ds"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  r = testing::run_command(lfgen + " depth --quiet " + quote(dir / "ds") + " --output " +
                           quote(dir / "est") + " --planes 24 --threads 2");
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  const Dataset source = Dataset::open(dir / "ds");
  const Dataset estimated = Dataset::open(dir / "est");
  CHECK_FALSE(source.has_depth());
  REQUIRE(estimated.has_depth());
  const SlabGeometry& g = source.geometry();
  std::vector<float> depth;
  for (int c = 0; c < g.camera_count(); ++c) {
    CAPTURE(c);
    CHECK(estimated.image_crc(c) == source.image_crc(c));
    for (int t = 0; t < source.tile_grid().count(); ++t) {
      const auto a = source.tile_bytes(c, t), b = estimated.tile_bytes(c, t);
      CHECK(std::equal(a.begin(), a.end(), b.begin(), b.end()));
    }
    estimated.decode_depth(c, depth);
    REQUIRE(depth.size() == static_cast<std::size_t>(g.image_width) * g.image_height);
    for (const float z : depth) REQUIRE(z > 0);
  }
  const auto& note = estimated.spec().provenance.at("depth_estimate");
  CHECK(note.at("generator") == "lfgen depth");
  CHECK(note.at("options").at("planes") == 24);

  // In place: refused now that it has depth, unless --force.
  r = testing::run_command(lfgen + " depth --quiet " + quote(dir / "est"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("already has depth maps (use --force") != std::string::npos);
  r = testing::run_command(lfgen + " depth --quiet --force --planes 16 " + quote(dir / "est"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  CHECK(Dataset::open(dir / "est")
            .spec()
            .provenance.at("depth_estimate")
            .at("options")
            .at("planes") == 16);
  // An existing --output is not replaced without --force.
  r = testing::run_command(lfgen + " depth --quiet " + quote(dir / "ds") + " --output " +
                           quote(dir / "est"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("already exists") != std::string::npos);
}

TEST_CASE("lfgen depth refuses bad options and parts, saying why") {
  testing::TempDir dir;
  const std::string lfgen = testing::program("lfgen");
  auto r =
      testing::run_command(lfgen + " synth --quiet --cameras 4x4 --size 16 --primitives 5 " +
                           "--tile-size 0 --samples 1 --no-depth --output " + quote(dir / "ds"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  const std::string ds = " " + quote(dir / "ds") + " --output " + quote(dir / "x");
  r = testing::run_command(lfgen + " depth" + ds + " --planes 2");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("planes must be 3..1024") != std::string::npos);
  r = testing::run_command(lfgen + " depth" + ds + " --disparity-range 3,1");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("not a finite interval") != std::string::npos);
  r = testing::run_command(lfgen + " depth" + ds + " --disparity-range 1");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("must be MIN,MAX") != std::string::npos);
  r = testing::run_command(lfgen + " depth" + ds + " --disparity-range -1,1e6");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("beyond") != std::string::npos);
  r = testing::run_command(lfgen + " depth " + quote(dir / "missing"));
  CHECK(r.exit_code == 1);
  r = testing::run_command(lfgen + " split --quiet " + quote(dir / "ds") + " --parts 2 --output " +
                           quote(dir / "parts"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  r = testing::run_command(lfgen + " depth " + quote(dir / "parts" / "ds.part-1-of-2"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("is a part") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "x"));
  CHECK(testing::run_command(lfgen + " depth --help").exit_code == 0);
}

}  // namespace
}  // namespace lf
