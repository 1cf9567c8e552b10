// Table 3: JPEG quality and chroma subsampling on dataset images: bytes, encode and decode time,
// and the PSNR the round trip keeps; for the synthetic light field also what it costs the
// rendered views (their PSNR against the ray-traced ground truth, with the images stored losslessly
// and with this setting).
#include <algorithm>

#include "acquire/import.h"
#include "codec/jpeg.h"
#include "common/image_metrics.h"
#include "common/progress.h"
#include "common/stats.h"
#include "dataset/decoded.h"
#include "lfbench/render_bench.h"
#include "render/render.h"

namespace lf::bench {

namespace fs = std::filesystem;

namespace {

struct Source {
  std::string name;
  std::vector<Image> images;
  const Dataset* light_field = nullptr;  // a lossless synthetic light field: views are scored too
};

// Mean PSNR against the ground truth of uv-bilinear views of `images` (a light field of the
// dataset's geometry) at the thesis's first viewpoints.
double view_psnr(const Dataset& dataset, const std::vector<Image>& images,
                 const std::vector<Viewer>& viewers, const std::vector<Image>& truths) {
  LightFieldView light_field{dataset.geometry(), {}};
  for (const Image& image : images) light_field.images.push_back(image.pixels.data());
  RenderOptions options;
  options.background = dataset.spec().background;
  std::vector<double> psnr;
  Image frame;
  for (std::size_t i = 0; i < viewers.size(); ++i) {
    render(light_field, viewers[i], options, frame);
    psnr.push_back(compare_images(frame, truths[i]).psnr_db);
  }
  return summarize(psnr).mean;
}

}  // namespace

Table jpeg_table(const RenderBenchSettings& settings) {
  const std::vector<int> qualities =
      settings.quick ? std::vector<int>{50, 95} : std::vector<int>{50, 60, 70, 80, 90, 95};
  const std::vector<ChromaSubsampling> subsamplings = {ChromaSubsampling::k420,
                                                       ChromaSubsampling::k444};

  // The synthetic light field stored losslessly: the default dataset's scene and geometry, raw.
  SynthParams params = runtime_dataset_params(settings.quick);
  params.encoding = Encoding::kRaw;
  const Dataset raw =
      cached_synthetic_dataset(settings, settings.quick ? "quick-raw" : "default-raw", params);
  std::vector<Source> sources;
  sources.push_back({"synthetic", decode_all(raw, settings.threads).images, &raw});
  if (fs::exists(settings.real_data)) {
    sources.push_back({"real",
                       read_views(scan_folder(real_import_options(settings)), settings.threads),
                       nullptr});
  }

  // The views the synthetic rows are scored on, at the dataset's own size.
  const SlabGeometry& g = raw.geometry();
  std::vector<Viewer> viewers;
  std::vector<Image> truths;
  for (const Vec3 v : thesis_path(std::min(settings.views, 4))) {
    viewers.push_back(default_viewer(g, eye_from_thesis_viewpoint(g, v.x, v.y, v.z), g.image_width,
                                     g.image_height));
    truths.push_back(cached_ground_truth(settings, raw, viewers.back()));
  }
  const double lossless_psnr = view_psnr(raw, sources[0].images, viewers, truths);

  Table table("JPEG settings on dataset images (" + std::to_string(sources[0].images.size()) +
                  " synthetic, " +
                  (sources.size() > 1 ? std::to_string(sources[1].images.size()) + " real"
                                      : std::string("no real")) +
                  "); views: uv-bilinear at the thesis's first " + std::to_string(viewers.size()) +
                  " viewpoints, lossless " + fixed(lossless_psnr, 2) + " dB",
              {"source", "quality", "subsampling", "images", "bytes_per_image", "bits_per_pixel",
               "encode_ms", "decode_ms", "image_psnr_db", "view_psnr_db", "view_psnr_lost_db"});
  std::size_t total = 0;
  for (const Source& source : sources) total += source.images.size();
  Progress progress("JPEG settings", total * qualities.size() * subsamplings.size(),
                    settings.progress);
  JpegCodec codec;
  for (const Source& source : sources) {
    for (const ChromaSubsampling subsampling : subsamplings) {
      for (const int quality : qualities) {
        std::vector<double> encode_ms, decode_ms, psnr;
        double bytes = 0;
        // Decoded into images of the right size already, so that decoding is timed, not allocation.
        std::vector<Image> decoded;
        for (const Image& image : source.images) decoded.emplace_back(image.width, image.height);
        for (std::size_t i = 0; i < source.images.size(); ++i) {
          const Image& image = source.images[i];
          std::vector<std::uint8_t> jpeg;
          encode_ms.push_back(time_frames(0, 1, [&] {
            const auto encoded = codec.encode(image, quality, subsampling);
            jpeg.assign(encoded.begin(), encoded.end());
          })[0]);
          decode_ms.push_back(time_frames(0, 1, [&] { codec.decode(jpeg, decoded[i]); })[0]);
          bytes += static_cast<double>(jpeg.size());
          psnr.push_back(compare_images(image, decoded[i]).psnr_db);
          progress.advance();
        }
        const double n = static_cast<double>(source.images.size());
        const double pixels = static_cast<double>(source.images[0].width) * source.images[0].height;
        std::string view = "", lost = "";
        if (source.light_field != nullptr) {
          const double p = view_psnr(*source.light_field, decoded, viewers, truths);
          view = fixed(p, 2);
          lost = fixed(lossless_psnr - p, 2);
        }
        table.add_row({source.name, std::to_string(quality), to_string(subsampling),
                       std::to_string(source.images.size()), fixed(bytes / n, 0),
                       fixed(8 * bytes / n / pixels, 3), fixed(summarize(encode_ms).median, 3),
                       fixed(summarize(decode_ms).median, 3), fixed(summarize(psnr).mean, 2), view,
                       lost});
      }
    }
  }
  progress.finish();
  return table;
}

}  // namespace lf::bench
