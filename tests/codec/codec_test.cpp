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

TEST_CASE("YCbCr planes compress to the RGB frame's JPEG, odd sizes, both DCTs") {
  // TurboJPEG's own planes of an image (rgb_to_yuv) through its YUV interface: the same JPEG as
  // from the RGB pixels, byte for byte, at 4:4:4 and for 4:2:0 frames of whole 16 px blocks. A
  // 4:2:0 frame with a partial block differs in that block only: the YUV interface fills it by
  // repeating the chroma plane's last sample, the RGB path repeats the last full-resolution
  // column and row before downsampling. The decoded frames then differ at the frame's right and
  // bottom edge by a few levels: within 45 dB of each other (measured 52-69 dB here).
  JpegCodec codec;
  for (const auto& size : {std::pair{1, 1}, std::pair{33, 17}, std::pair{64, 48}, std::pair{50, 9},
                           std::pair{40, 64}, std::pair{64, 63}}) {
    const Image image = testing::smooth_image(size.first, size.second, 4);
    for (const auto subsampling : {ChromaSubsampling::k444, ChromaSubsampling::k420}) {
      YuvImage planes;
      codec.rgb_to_yuv(image, subsampling, planes);
      CHECK(planes.luma_width() ==
            (subsampling == ChromaSubsampling::k420 ? size.first + size.first % 2 : size.first));
      for (const JpegDct dct : {JpegDct::kAccurate, JpegDct::kFast}) {
        CAPTURE(size.first);
        CAPTURE(size.second);
        CAPTURE(to_string(subsampling));
        CAPTURE(to_string(dct));
        std::vector<std::uint8_t> from_rgb, from_planes;
        codec.encode_into(image.pixels.data(), image.width, image.height, 90, subsampling, from_rgb,
                          dct);
        codec.encode_yuv_into(planes, 90, from_planes, dct);
        const bool whole_blocks = size.first % 16 == 0 && size.second % 16 == 0;
        if (subsampling == ChromaSubsampling::k444 || whole_blocks) {
          CHECK(from_planes == from_rgb);
        } else {
          CHECK(compare_images(decode_jpeg(from_planes), decode_jpeg(from_rgb)).psnr_db >= 45);
        }
      }
    }
  }
  CHECK(parse_jpeg_dct("fast") == JpegDct::kFast);
  CHECK(parse_jpeg_dct(to_string(JpegDct::kAccurate)) == JpegDct::kAccurate);
  CHECK_THROWS_WITH_AS(parse_jpeg_dct("float"), "'float' is not a JPEG DCT (accurate or fast)",
                       Error);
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
