#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>

#include "cli/cli.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/parse.h"
#include "lfmodel/lfmodel.h"

namespace po = boost::program_options;

namespace lf::lfmodel {

using model::Parameters;

nlohmann::json to_json(const Parameters& p) {
  return {{"latency_s", p.link.latency_s},
          {"bandwidth_bps", p.link.bandwidth_bps},
          {"client_pixel_s", p.client_pixel_s},
          {"server_pixel_s", p.server_pixel_s},
          {"server_encode_pixel_s", p.server_encode_pixel_s},
          {"frame_bits_per_pixel", p.frame_bits_per_pixel},
          {"stored_bits_per_pixel", p.stored_bits_per_pixel},
          {"client_decode_pixel_s", p.client_decode_pixel_s},
          {"server_cores", p.server_cores},
          {"cameras", p.cameras},
          {"image_width", p.image_width},
          {"image_height", p.image_height},
          {"ondemand_pixels_per_frame", p.ondemand_pixels_per_frame},
          {"ondemand_fetches_per_frame", p.ondemand_fetches_per_frame},
          {"client_ondemand_pixel_s", p.client_ondemand_pixel_s}};
}

namespace {

Parameters parameters_from_json(const nlohmann::json& j, const std::string& where) {
  try {
    Parameters p;
    p.link.latency_s = j.at("latency_s").get<double>();
    p.link.bandwidth_bps = j.at("bandwidth_bps").get<double>();
    p.client_pixel_s = j.at("client_pixel_s").get<std::array<double, 4>>();
    p.server_pixel_s = j.at("server_pixel_s").get<std::array<double, 4>>();
    p.server_encode_pixel_s = j.at("server_encode_pixel_s").get<double>();
    p.frame_bits_per_pixel = j.at("frame_bits_per_pixel").get<double>();
    p.stored_bits_per_pixel = j.at("stored_bits_per_pixel").get<double>();
    p.client_decode_pixel_s = j.at("client_decode_pixel_s").get<double>();
    p.server_cores = j.at("server_cores").get<int>();
    p.cameras = j.at("cameras").get<int>();
    p.image_width = j.at("image_width").get<int>();
    p.image_height = j.at("image_height").get<int>();
    p.ondemand_pixels_per_frame = j.at("ondemand_pixels_per_frame").get<double>();
    p.ondemand_fetches_per_frame = j.at("ondemand_fetches_per_frame").get<double>();
    p.client_ondemand_pixel_s = j.at("client_ondemand_pixel_s").get<double>();
    if (!(p.link.bandwidth_bps > 0) || p.link.latency_s < 0 || p.server_cores < 1)
      throw Error("values out of range");
    return p;
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": " + e.what());
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

}  // namespace

Parameters read_parameters(const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_text_file(file));
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(file + ": not valid JSON (" + e.what() + ")");
  }
  return parameters_from_json(j.contains("parameters") ? j.at("parameters") : j, file);
}

// The thesis's own testbed (its Table 5.2 and eq. 5.12): L = 0.675 ms, B = 97.5 Mb/s in binary
// megabits, 8 bits per pixel, C_r = 1.135790e-4 ms per pixel, a dual-processor server, 16x16
// cameras, four 512x512 images per on-demand frame.
Parameters thesis_parameters() {
  Parameters p;
  p.link = {0.675e-3, 97.5 * 1024 * 1024};
  p.client_pixel_s.fill(1.135790e-7);
  p.server_pixel_s.fill(1.135790e-7);
  p.frame_bits_per_pixel = 8;
  p.stored_bits_per_pixel = 8;
  p.server_cores = 2;
  p.cameras = 256;
  p.image_width = p.image_height = 512;
  p.ondemand_pixels_per_frame = 4.0 * 512 * 512;
  p.ondemand_fetches_per_frame = 4;
  return p;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::vector<double> parse_list(const std::string& text, bool rate) {
  std::vector<double> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    double scale = 1;
    if (rate && !item.empty()) {
      const char unit = item.back();
      if (unit == 'k' || unit == 'K') scale = 1e3;
      if (unit == 'M') scale = 1e6;
      if (unit == 'G') scale = 1e9;
      if (scale != 1) item.pop_back();
    }
    out.push_back(parse_double(item) * scale);
  }
  if (out.empty()) throw cli::UsageError("empty list '" + text + "'");
  return out;
}

std::string fmt_ms(double s) {
  return std::isinf(s) ? "inf" : fmt::format("{:.2f}", 1e3 * s);
}

}  // namespace lf::lfmodel
