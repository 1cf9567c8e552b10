// Table 3b: a remote JPEG frame's two costs, the render and the encode, on one core, by how the
// frame reaches the encoder: RGB8 pixels compressed by tjCompress2 (which converts colour itself),
// or YCbCr planes from the renderer (render.h) compressed by tjCompressFromYUVPlanes with the
// accurate or the fast DCT; with each JPEG's PSNR against the raw frame, and, as the floor under
// any encode, the entropy coder alone: libjpeg writing the frame's own quantised coefficients
// again (jpeg_write_coefficients: Huffman coding and markers, no colour conversion, DCT or
// quantisation).
#include <cstddef>
#include <cstdio>  // before jpeglib.h, which uses size_t and FILE without including them
#include <cstdlib>

#include <jpeglib.h>

#include "codec/jpeg.h"
#include "common/error.h"
#include "common/image_metrics.h"
#include "common/progress.h"
#include "common/stats.h"
#include "dataset/decoded.h"
#include "lfbench/render_bench.h"
#include "render/render.h"

namespace lf::bench {

namespace {

// Milliseconds of libjpeg's entropy coding of `jpeg`'s coefficients, `repeats` times.
std::vector<double> entropy_coder_ms(std::span<const std::uint8_t> jpeg, int warmup, int repeats) {
  jpeg_decompress_struct src{};
  jpeg_error_mgr errors{};
  src.err = jpeg_std_error(&errors);
  jpeg_create_decompress(&src);
  jpeg_mem_src(&src, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  if (jpeg_read_header(&src, TRUE) != JPEG_HEADER_OK) throw Error("not a JPEG");
  jvirt_barray_ptr* coefficients = jpeg_read_coefficients(&src);
  const auto ms = time_frames(warmup, repeats, [&] {
    jpeg_compress_struct dst{};
    dst.err = &errors;
    jpeg_create_compress(&dst);
    unsigned char* out = nullptr;
    unsigned long out_size = 0;
    jpeg_mem_dest(&dst, &out, &out_size);
    jpeg_copy_critical_parameters(&src, &dst);
    dst.optimize_coding = FALSE;  // the standard tables, as TurboJPEG writes them
    jpeg_write_coefficients(&dst, coefficients);
    jpeg_finish_compress(&dst);
    jpeg_destroy_compress(&dst);
    std::free(out);
  });
  jpeg_finish_decompress(&src);
  jpeg_destroy_decompress(&src);
  return ms;
}

}  // namespace

Table frame_table(const RenderBenchSettings& settings, const Dataset& dataset) {
  const DecodedLightField decoded = decode_all(dataset, settings.threads);
  const LightFieldView light_field = decoded.view();
  const SlabGeometry& g = dataset.geometry();
  const std::vector<Vec3> path = thesis_path(settings.views);
  constexpr int kQuality = 90;
  Table table(
      "Remote JPEG frames, render and encode: " + dataset.name() + ", " +
          std::to_string(path.size()) +
          " viewpoints of the thesis's path, uv-bilinear, q90 4:2:0, one core",
      {"size", "input", "dct", "frames", "render_ms_median", "encode_ms_median", "total_ms_median",
       "frames_per_s", "entropy_ms_median", "jpeg_kb_mean", "psnr_db_vs_raw", "simd"});
  struct Variant {
    const char* input;
    JpegDct dct;
  };
  const Variant variants[] = {
      {"rgb", JpegDct::kAccurate}, {"ycc", JpegDct::kAccurate}, {"ycc", JpegDct::kFast}};
  Progress progress("remote JPEG frames", settings.sizes.size() * path.size(), settings.progress);
  JpegCodec codec;
  RenderOptions options;
  options.background = dataset.spec().background;
  for (const int size : settings.sizes) {
    struct Figures {
      std::vector<double> render, encode, total, entropy, kb, psnr;
    };
    Figures by_variant[3];
    for (const Vec3 v : path) {
      const Viewer viewer =
          default_viewer(g, eye_from_thesis_viewpoint(g, v.x, v.y, v.z), size, size);
      Image raw, decoded_frame;
      render(light_field, viewer, options, raw);
      for (int k = 0; k < 3; ++k) {
        const Variant& variant = variants[k];
        Figures& f = by_variant[k];
        Image rgb;
        YuvImage planes;
        planes.subsampling = ChromaSubsampling::k420;
        std::vector<std::uint8_t> jpeg;
        const bool ycc = std::string(variant.input) == "ycc";
        // Render and encode timed separately, each over the same repeats, alternating.
        for (int r = 0; r < settings.warmup + settings.repeats; ++r) {
          const auto t0 = std::chrono::steady_clock::now();
          if (ycc) {
            render(light_field, viewer, options, planes);
          } else {
            render(light_field, viewer, options, rgb);
          }
          const auto t1 = std::chrono::steady_clock::now();
          if (ycc) {
            codec.encode_yuv_into(planes, kQuality, jpeg, variant.dct);
          } else {
            codec.encode_into(rgb.pixels.data(), rgb.width, rgb.height, kQuality,
                              ChromaSubsampling::k420, jpeg, variant.dct);
          }
          const auto t2 = std::chrono::steady_clock::now();
          if (r < settings.warmup) continue;
          const auto ms = [](auto a, auto b) {
            return std::chrono::duration<double, std::milli>(b - a).count();
          };
          f.render.push_back(ms(t0, t1));
          f.encode.push_back(ms(t1, t2));
          f.total.push_back(ms(t0, t2));
        }
        const auto entropy = entropy_coder_ms(jpeg, settings.warmup, settings.repeats);
        f.entropy.insert(f.entropy.end(), entropy.begin(), entropy.end());
        f.kb.push_back(static_cast<double>(jpeg.size()) / 1e3);
        codec.decode(jpeg, decoded_frame);
        f.psnr.push_back(compare_images(raw, decoded_frame).psnr_db);
      }
      progress.advance();
    }
    for (int k = 0; k < 3; ++k) {
      const Figures& f = by_variant[k];
      const double total = summarize(f.total).median;
      table.add_row({std::to_string(size), variants[k].input, to_string(variants[k].dct),
                     std::to_string(f.total.size()), fixed(summarize(f.render).median, 3),
                     fixed(summarize(f.encode).median, 3), fixed(total, 3),
                     fixed(total > 0 ? 1e3 / total : 0, 0), fixed(summarize(f.entropy).median, 3),
                     fixed(summarize(f.kb).mean, 1), fixed(summarize(f.psnr).mean, 2),
                     to_string(simd_level())});
    }
  }
  progress.finish();
  return table;
}

}  // namespace lf::bench
