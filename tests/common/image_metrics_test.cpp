#include "common/image_metrics.h"

#include <cmath>

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("PSNR of images one level apart everywhere is 20 log10(255)") {
  Image a(8, 4), b(8, 4);
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    a.pixels[i] = 100;
    b.pixels[i] = 101;
  }
  const ImageError e = compare_images(a, b);
  CHECK(e.mse == doctest::Approx(1.0));
  CHECK(e.psnr_db == doctest::Approx(20 * std::log10(255.0)));
  CHECK(e.max_abs == 1);
  CHECK(e.mean_abs == doctest::Approx(1.0));
}

TEST_CASE("PSNR: a single differing sample") {
  Image a(10, 10), b(10, 10);
  b.pixels[7] = 30;  // one of 300 samples off by 30: mse = 900 / 300 = 3
  const ImageError e = compare_images(a, b);
  CHECK(e.mse == doctest::Approx(3.0));
  CHECK(e.psnr_db == doctest::Approx(10 * std::log10(255.0 * 255.0 / 3.0)));
  CHECK(e.max_abs == 30);
}

TEST_CASE("identical images have infinite PSNR, and different sizes are an error") {
  Image a(3, 3);
  CHECK(std::isinf(compare_images(a, a).psnr_db));
  CHECK_THROWS_AS(compare_images(a, Image(3, 4)), Error);
}

TEST_CASE("heat map is black where equal and white at full scale") {
  Image a(2, 1), b(2, 1);
  b.set(1, 0, {64, 0, 0});
  const Image heat = error_heat_map(a, b, 64);
  CHECK(heat.at(0, 0) == Rgb8{0, 0, 0});
  CHECK(heat.at(1, 0) == Rgb8{255, 255, 255});
}

}  // namespace
}  // namespace lf
