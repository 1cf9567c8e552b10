// lfmodel predict: what-if tables from the cost model.
#include <fmt/format.h>

#include <iostream>

#include "cli/cli.h"
#include "lfmodel/lfmodel.h"
#include "render/scheme.h"

namespace po = boost::program_options;

namespace lf::lfmodel {

using model::Parameters;

int predict(int argc, const char* const* argv) {
  std::string calibration, sizes_text = "128,256,512,640,768,1024,1152,1536,2048",
                           clients_text = "1,2,4,8,16,32", bandwidths_text = "10M,100M,1G,10G",
                           scheme_text = "uv-bilinear";
  po::options_description options(
      "lfmodel predict [options]\n\n"
      "What-if tables from the cost model (like the thesis's Tables 5.10-5.13): each model's\n"
      "transfer, render and total time and frame rate per resolution and bandwidth, and the\n"
      "remote model's queue as clients join.\n\noptions");
  auto add = options.add_options();
  add("help,h", "show this help");
  add("calibration", po::value<std::string>(&calibration)->default_value(""),
      "parameters from lfmodel calibrate");
  add("thesis", "use the thesis's own parameters (its Table 5.2)");
  add("sizes", po::value<std::string>(&sizes_text)->default_value(sizes_text),
      "square frame sizes");
  add("clients", po::value<std::string>(&clients_text)->default_value(clients_text),
      "client counts");
  add("bandwidths", po::value<std::string>(&bandwidths_text)->default_value(bandwidths_text),
      "link rates, bit/s (k, M, G suffixes)");
  add("scheme", po::value<std::string>(&scheme_text)->default_value(scheme_text),
      "interpolation scheme");
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  Parameters base;
  if (vm.count("thesis")) {
    base = thesis_parameters();
  } else if (!calibration.empty()) {
    base = read_parameters(calibration);
  } else {
    throw cli::UsageError("give --calibration FILE (from lfmodel calibrate) or --thesis");
  }
  const int scheme = static_cast<int>(parse_scheme(scheme_text));
  const auto sizes = parse_list(sizes_text, false);
  const auto clients = parse_list(clients_text, false);
  const auto bandwidths = parse_list(bandwidths_text, true);

  std::cout << "Parameters: L = " << fmt::format("{:.3f}", 1e3 * base.link.latency_s)
            << " ms, C_r(client) = "
            << fmt::format("{:.3g}", base.client_pixel_s[static_cast<std::size_t>(scheme)])
            << " s/px, C_r(server) = "
            << fmt::format("{:.3g}", base.server_pixel_s[static_cast<std::size_t>(scheme)])
            << " s/px, frame " << fmt::format("{:.2f}", base.frame_bits_per_pixel)
            << " bit/px, stored " << fmt::format("{:.2f}", base.stored_bits_per_pixel)
            << " bit/px, " << base.server_cores << " server cores\n";
  for (const model::Model m :
       {model::Model::kRemote, model::Model::kLocal, model::Model::kOnDemand}) {
    std::cout << "\n"
              << to_string(m) << ", one client: "
              << (m == model::Model::kLocal ? "download ms (once) / frame ms / fps"
                                            : "transfer ms + render ms = total ms / fps")
              << "\n";
    std::cout << fmt::format("{:>10}", "size");
    for (const double b : bandwidths)
      std::cout << fmt::format(" | {:>34}", fmt::format("{:g} Mb/s", b / 1e6));
    std::cout << "\n";
    for (const double size : sizes) {
      std::cout << fmt::format("{:>10}", fmt::format("{}x{}", size, size));
      for (const double b : bandwidths) {
        Parameters p = base;
        p.link.bandwidth_bps = b;
        if (m == model::Model::kLocal) {
          // The thesis's local model downloads a dataset of the frame's own resolution.
          p.image_width = p.image_height = static_cast<int>(size);
        }
        const model::Prediction r =
            model::predict(p, {m, static_cast<int>(size), static_cast<int>(size), scheme, 1, 0});
        const std::string cell =
            m == model::Model::kLocal
                ? fmt::format("{} / {} / {:.1f}", fmt_ms(r.setup_s), fmt_ms(r.total_s), r.fps())
                : fmt::format("{} + {} = {} / {:.1f}", fmt_ms(r.transfer_s), fmt_ms(r.render_s),
                              fmt_ms(r.total_s), r.fps());
        std::cout << fmt::format(" | {:>34}", cell);
      }
      std::cout << "\n";
    }
  }
  std::cout << "\nremote, closed loop, at " << fmt::format("{:g}", base.link.bandwidth_bps / 1e6)
            << " Mb/s: queue ms / total ms / fps per client (rho; * saturated)\n";
  std::cout << fmt::format("{:>10}", "clients");
  for (const double size : sizes)
    std::cout << fmt::format(" | {:>30}", fmt::format("{}x{}", size, size));
  std::cout << "\n";
  for (const double n : clients) {
    std::cout << fmt::format("{:>10}", n);
    for (const double size : sizes) {
      const model::Prediction r =
          model::predict(base, {model::Model::kRemote, static_cast<int>(size),
                                static_cast<int>(size), scheme, static_cast<int>(n), 0});
      std::cout << fmt::format(
          " | {:>30}", fmt::format("{} / {} / {:.1f} ({:.2f}{})", fmt_ms(r.queue_s),
                                   fmt_ms(r.total_s), r.fps(), r.rho, r.saturated ? "*" : ""));
    }
    std::cout << "\n";
  }
  return 0;
}

}  // namespace lf::lfmodel
