// The renderer's YCbCr output (render() into a YuvImage): exactly the planes TurboJPEG's own
// colour conversion makes of the RGB8 frame (tjEncodeYUVPlanes), at every instruction set level,
// at odd sizes and with threads; and the JPEG made from them, the RGB path's JPEG byte for byte
// wherever TurboJPEG's two paths pad alike (tests/codec says where they do not).
//
// The planes' tolerance is zero on purpose: the conversion and the 4:2:0 downsampling are
// libjpeg's integer arithmetic reproduced exactly (common/yuv_image.h), and the padding of odd
// sizes is TurboJPEG's, so any difference at all is a bug, not rounding.
#include <random>
#include <string>
#include <vector>

#include "codec/jpeg.h"
#include "common/image_metrics.h"
#include "fixture.h"
#include "render/loops.h"
#include "render/render.h"
#include "render/simd.h"
#include "testing/testing.h"

namespace lf {
namespace {

struct SimdLevelScope {
  explicit SimdLevelScope(SimdLevel level) { set_simd_level(level); }
  ~SimdLevelScope() { set_simd_level(best_simd_level()); }
};

std::vector<SimdLevel> levels_here() {
  std::vector<SimdLevel> out;
  for (const SimdLevel level : kAllSimdLevels) {
    if (level <= best_simd_level()) out.push_back(level);
  }
  return out;
}

// The first differing byte of two frames' planes, or "" when they are equal.
std::string plane_difference(const YuvImage& a, const YuvImage& b) {
  if (a.width != b.width || a.height != b.height || a.subsampling != b.subsampling)
    return "different layouts";
  for (int c = 0; c < 3; ++c) {
    for (int y = 0; y < a.plane_height(c); ++y) {
      for (int x = 0; x < a.plane_width(c); ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * a.plane_width(c) + x;
        if (a.plane(c)[i] != b.plane(c)[i]) {
          return "plane " + std::to_string(c) + " (" + std::to_string(x) + "," + std::to_string(y) +
                 "): " + std::to_string(a.plane(c)[i]) + " against " +
                 std::to_string(b.plane(c)[i]);
        }
      }
    }
  }
  return "";
}

TEST_CASE("the conversions of every level give the portable bytes, on every value") {
  std::mt19937 rng(11);
  // Rows of random pixels, with the extremes (black, white, pure primaries) at the start.
  for (const int pixels : {2, 14, 16, 18, 46, 256, 1024}) {
    std::vector<std::uint8_t> rgb0(3 * pixels + detail::kYccOverread),
        rgb1(3 * pixels + detail::kYccOverread);
    for (std::uint8_t& v : rgb0) v = static_cast<std::uint8_t>(rng());
    for (std::uint8_t& v : rgb1) v = static_cast<std::uint8_t>(rng());
    const std::uint8_t extremes[] = {0, 0, 0, 255, 255, 255, 255, 0, 0, 0, 255, 0, 0, 0, 255};
    for (std::size_t i = 0; i < sizeof extremes && i < 3 * static_cast<std::size_t>(pixels); ++i)
      rgb0[i] = extremes[i];
    const auto convert = [&](SimdLevel level) {
      const detail::YccLoops& ycc = detail::ycc_loops(level);
      std::vector<std::uint8_t> out(8 * static_cast<std::size_t>(pixels));
      std::uint8_t* p = out.data();
      ycc.rows420(rgb0.data(), rgb1.data(), pixels, p, p + pixels, p + 2 * pixels,
                  p + 2 * pixels + pixels / 2);
      p += 3 * pixels;
      ycc.row444(rgb0.data(), pixels, p, p + pixels, p + 2 * pixels);
      return out;
    };
    const std::vector<std::uint8_t> portable = convert(SimdLevel::kPortable);
    for (const SimdLevel level : levels_here()) {
      CAPTURE(pixels);
      CAPTURE(to_string(level));
      CHECK(convert(level) == portable);
    }
  }
}

TEST_CASE("YCbCr frames are TurboJPEG's conversion of the RGB frames, every level, odd sizes") {
  SlabGeometry g = testing::small_geometry();
  g.image_width = 64;
  g.image_height = 48;
  g.pixel_pitch_s = 0.04;
  g.pixel_pitch_t = 0.05;
  const testing::TestLightField lf = testing::noise_light_field(g, 21);
  JpegCodec codec;
  // Widths and heights odd, even, and not multiples of 16 (the vector conversions' width, and a
  // 4:2:0 JPEG's block), beside multiples of it.
  const int sizes[][2] = {{1, 1}, {2, 3}, {33, 17}, {61, 47}, {64, 64}, {129, 50}, {200, 151}};
  for (const auto& size : sizes) {
    const Viewer viewer = default_viewer(g, {0.3, -0.2, 6}, size[0], size[1]);
    for (const Scheme scheme : kPlaneSchemes) {
      RenderOptions options;
      options.scheme = scheme;
      options.background = {250, 3, 40};
      Image rgb;
      render(lf.view(), viewer, options, rgb);
      for (const ChromaSubsampling subsampling :
           {ChromaSubsampling::k420, ChromaSubsampling::k444}) {
        YuvImage expected;
        codec.rgb_to_yuv(rgb, subsampling, expected);
        for (const SimdLevel level : levels_here()) {
          CAPTURE(size[0]);
          CAPTURE(size[1]);
          CAPTURE(to_string(scheme));
          CAPTURE(to_string(subsampling));
          CAPTURE(to_string(level));
          const SimdLevelScope scope(level);
          YuvImage planes;
          planes.subsampling = subsampling;
          render(lf.view(), viewer, options, planes);
          REQUIRE(planes.data.size() == expected.data.size());
          CHECK_MESSAGE(plane_difference(planes, expected).empty(),
                        plane_difference(planes, expected));
        }
      }
    }
  }
}

TEST_CASE("YCbCr frames rendered by threads, or from tiles, are the same planes") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 4);
  const SlabGeometry& g = lf.geometry;
  const TileGrid grid(g.image_width, g.image_height, 8);
  std::vector<Image> tiles;
  TiledLightFieldView tiled{g, grid, {}};
  for (int c = 0; c < g.camera_count(); ++c) {
    for (int t = 0; t < grid.count(); ++t) {
      const TileRect r = grid.rect(t);
      tiles.push_back(crop(lf.images[static_cast<std::size_t>(c)], r.x, r.y, r.width, r.height));
    }
  }
  for (const Image& tile : tiles) tiled.tiles.push_back(tile.pixels.data());
  for (const ChromaSubsampling subsampling : {ChromaSubsampling::k420, ChromaSubsampling::k444}) {
    for (const auto& size : {std::pair{97, 71}, std::pair{64, 66}}) {
      CAPTURE(to_string(subsampling));
      CAPTURE(size.first);
      const Viewer viewer = default_viewer(g, {-0.3, 0.2, 5}, size.first, size.second);
      RenderOptions options;
      options.scheme = Scheme::kQuadrilinear;
      YuvImage one, three, from_tiles;
      one.subsampling = three.subsampling = from_tiles.subsampling = subsampling;
      render(lf.view(), viewer, options, one);
      options.threads = 3;
      render(lf.view(), viewer, options, three);
      options.threads = 1;
      render(tiled, viewer, options, from_tiles);
      CHECK(plane_difference(three, one).empty());
      CHECK(plane_difference(from_tiles, one).empty());
    }
  }
}

TEST_CASE("a JPEG from the YCbCr frame is the JPEG from the RGB frame, both DCTs") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 9);
  JpegCodec codec;
  for (const auto& size : {std::pair{61, 47}, std::pair{50, 9}, std::pair{128, 96}}) {
    const Viewer viewer = default_viewer(lf.geometry, {0.1, 0.3, 7}, size.first, size.second);
    const RenderOptions options;
    Image rgb;
    render(lf.view(), viewer, options, rgb);
    for (const ChromaSubsampling subsampling : {ChromaSubsampling::k420, ChromaSubsampling::k444}) {
      for (const JpegDct dct : {JpegDct::kAccurate, JpegDct::kFast}) {
        CAPTURE(size.first);
        CAPTURE(to_string(subsampling));
        CAPTURE(to_string(dct));
        YuvImage planes;
        planes.subsampling = subsampling;
        render(lf.view(), viewer, options, planes);
        std::vector<std::uint8_t> from_rgb, from_planes;
        codec.encode_into(rgb.pixels.data(), rgb.width, rgb.height, 90, subsampling, from_rgb, dct);
        codec.encode_yuv_into(planes, 90, from_planes, dct);
        Image decoded, decoded_rgb;
        codec.decode(from_planes, decoded);
        codec.decode(from_rgb, decoded_rgb);
        // Identical JPEGs where TurboJPEG's YUV interface pads as its RGB path does: 4:4:4, and
        // 4:2:0 of whole 16 px blocks; otherwise the partial edge blocks differ a little
        // (tests/codec: repeated chroma samples against repeated pixels), within 45 dB.
        if (subsampling == ChromaSubsampling::k444 ||
            (size.first % 16 == 0 && size.second % 16 == 0)) {
          CHECK(from_planes == from_rgb);
        } else {
          CHECK(compare_images(decoded, decoded_rgb).psnr_db >= 45);
        }
        CHECK(decoded.width == size.first);
        CHECK(decoded.height == size.second);
        // Noise is the worst case for JPEG; the frame still decodes to the picture.
        CHECK(compare_images(rgb, decoded).psnr_db > 20);
      }
    }
  }
}

}  // namespace
}  // namespace lf
