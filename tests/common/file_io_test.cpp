#include "common/file_io.h"

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

int entries(const fs::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST_CASE("write_file_atomic writes the content and leaves no temporary file") {
  testing::TempDir dir;
  write_file_atomic(dir / "a.txt", std::string_view("first"));
  write_file_atomic(dir / "a.txt", std::string_view("second"));
  CHECK(read_text_file(dir / "a.txt") == "second");
  CHECK(entries(dir.path()) == 1);
}

TEST_CASE("write_file_atomic into a missing directory fails with the path in the message") {
  testing::TempDir dir;
  CHECK_THROWS_WITH_AS(write_file_atomic(dir / "missing" / "a.txt", std::string_view("x")),
                       doctest::Contains("missing"), Error);
}

TEST_CASE("read_file of a missing file names it") {
  CHECK_THROWS_WITH_AS(read_file("/nonexistent/file.bin"),
                       doctest::Contains("/nonexistent/file.bin"), Error);
}

TEST_CASE("AtomicDirectory appears only on commit") {
  testing::TempDir dir;
  const fs::path target = dir / "dataset";
  {
    AtomicDirectory staging(target, false);
    write_file_atomic(staging.staging() / "x", std::string_view("1"));
    CHECK_FALSE(fs::exists(target));
  }
  CHECK_FALSE(fs::exists(target));
  CHECK(entries(dir.path()) == 0);  // the abandoned staging tree is gone

  {
    AtomicDirectory staging(target, false);
    write_file_atomic(staging.staging() / "x", std::string_view("1"));
    staging.commit();
  }
  CHECK(read_text_file(target / "x") == "1");

  CHECK_THROWS_WITH_AS(AtomicDirectory(target, false), doctest::Contains("already exists"), Error);

  {
    AtomicDirectory staging(target, true);
    write_file_atomic(staging.staging() / "y", std::string_view("2"));
    staging.commit();
  }
  CHECK_FALSE(fs::exists(target / "x"));
  CHECK(read_text_file(target / "y") == "2");
  CHECK(entries(dir.path()) == 1);
}

}  // namespace
}  // namespace lf
