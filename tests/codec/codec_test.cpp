#include "codec/image_file.h"
#include "codec/jpeg.h"
#include "codec/png.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/image_metrics.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("PNG round trip is exact") {
  const Image image = testing::noise_image(37, 21, 5);
  const Image back = decode_png(encode_png(image));
  CHECK(back.width == 37);
  CHECK(back.height == 21);
  CHECK(back.pixels == image.pixels);
}

TEST_CASE("JPEG round trip keeps smooth content close") {
  const Image image = testing::smooth_image(64, 48, 3);
  for (const auto subsampling : {ChromaSubsampling::k444, ChromaSubsampling::k420}) {
    const Image back = decode_jpeg(encode_jpeg(image, 95, subsampling));
    REQUIRE(back.width == 64);
    CHECK(compare_images(image, back).psnr_db > 38);
  }
}

TEST_CASE("JPEG codec reuses its buffer and reads headers") {
  JpegCodec codec;
  const Image a = testing::smooth_image(32, 16, 1);
  const auto first = codec.encode(a, 80, ChromaSubsampling::k420);
  const std::vector<std::uint8_t> copy(first.begin(), first.end());
  const JpegHeader h = codec.header(copy);
  CHECK(h.width == 32);
  CHECK(h.height == 16);
  const auto second = codec.encode(a, 80, ChromaSubsampling::k420);
  CHECK(second.data() == first.data());
}

TEST_CASE("JPEG headers tell the chroma subsampling, tables tell the quality") {
  const Image image = testing::smooth_image(32, 32, 6);
  JpegCodec codec;
  for (const int quality : {10, 50, 75, 92, 100}) {
    for (const auto subsampling : {ChromaSubsampling::k444, ChromaSubsampling::k420}) {
      const auto bytes = encode_jpeg(image, quality, subsampling);
      CHECK(codec.header(bytes).subsampling == subsampling);
      const JpegQuality q = estimate_jpeg_quality(bytes);
      CHECK(q.quality == quality);
      CHECK(q.exact);
    }
  }
  CHECK_THROWS_WITH_AS(estimate_jpeg_quality(encode_png(image)),
                       doctest::Contains("no JPEG quantisation table"), Error);
}

TEST_CASE("corrupt and truncated JPEG data is an error, not a crash") {
  const auto jpeg = encode_jpeg(testing::smooth_image(64, 64, 2), 90);
  const std::vector<std::uint8_t> truncated(jpeg.begin(),
                                            jpeg.begin() + static_cast<long>(jpeg.size() / 2));
  CHECK_THROWS_AS(decode_jpeg(truncated), Error);
  const std::vector<std::uint8_t> garbage = {0xFF, 0xD8, 0xFF, 0x00, 0x01, 0x02};
  CHECK_THROWS_AS(decode_jpeg(garbage), Error);
  CHECK_THROWS_AS(decode_jpeg({}), Error);
  JpegCodec codec;
  Image out;
  std::vector<std::uint8_t> wrong_size = jpeg;
  CHECK_THROWS_WITH_AS(codec.decode_into(wrong_size, nullptr, 32, 32, 96),
                       doctest::Contains("expected 32x32"), Error);
}

TEST_CASE("image files by extension and by content") {
  testing::TempDir dir;
  const Image image = testing::smooth_image(20, 10, 4);
  write_image_file(dir / "a.png", image);
  write_image_file(dir / "a.jpg", image, 95);
  CHECK(read_image_file(dir / "a.png").pixels == image.pixels);
  CHECK(compare_images(read_image_file(dir / "a.jpg"), image).psnr_db > 35);
  CHECK_THROWS_WITH_AS(write_image_file(dir / "a.bmp", image),
                       doctest::Contains("unknown image extension"), Error);
  write_file_atomic(dir / "junk.png", std::string_view("not an image"));
  CHECK_THROWS_WITH_AS(read_image_file(dir / "junk.png"), doctest::Contains("junk.png"), Error);
}

}  // namespace
}  // namespace lf
