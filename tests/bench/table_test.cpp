#include "lfbench/table.h"

#include <sstream>

#include "common/error.h"
#include "common/file_io.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("tables print aligned and write RFC 4180 CSV") {
  bench::Table t("Example", {"name", "ms"});
  t.add_row({"uv-bilinear", bench::fixed(0.4567, 3)});
  t.add_row({"a, \"quoted\" one", bench::fixed(12.0, 1)});
  CHECK_THROWS_WITH_AS(t.add_row({"short"}), doctest::Contains("1 cells for 2 columns"), Error);
  CHECK(t.csv() == "name,ms\nuv-bilinear,0.457\n\"a, \"\"quoted\"\" one\",12.0\n");
  std::ostringstream out;
  t.print(out);
  CHECK(out.str() ==
        "\nExample\nname                ms\nuv-bilinear      0.457\na, \"quoted\" one   12.0\n");
  testing::TempDir dir;
  t.write_csv(dir / "t.csv");
  CHECK(read_text_file(dir / "t.csv") == t.csv());
  CHECK(bench::fixed(1.0 / 0.0, 2) == "inf");
}

}  // namespace
}  // namespace lf
