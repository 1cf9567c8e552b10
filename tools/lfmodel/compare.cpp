// lfmodel compare: a load-generator run beside the model.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>
#include <tuple>

#include "cli/cli.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/parse.h"
#include "lfmodel/lfmodel.h"
#include "render/scheme.h"

namespace po = boost::program_options;

namespace lf::lfmodel {

using model::Parameters;

double Group::rate() const {
  double sum = 0;
  for (const auto& [client, span] : spans) {
    const double seconds = (span.second - span.first) / 1e3;
    if (seconds > 0) sum += frames_of.at(client) / seconds;
  }
  return spans.empty() ? 0 : sum / static_cast<double>(spans.size());
}

std::vector<Group> read_groups(const std::string& file, int warmup_frames) {
  std::istringstream in(read_text_file(file));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream h(line);
    for (std::string f; std::getline(h, f, ',');) header.push_back(f);
  }
  const auto column = [&](const char* name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end())
      throw Error(file + ": no column '" + name + "' (not a frames.csv of lfloadgen?)");
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t c_clients = column("clients"), c_width = column("width"),
                    c_height = column("height"), c_scheme = column("scheme"),
                    c_client = column("client"), c_frame = column("frame"), c_mode = column("mode"),
                    c_start = column("start_ms"), c_render = column("render_ms"),
                    c_transfer = column("transfer_ms"), c_queue = column("queue_ms"),
                    c_server = column("server_ms"), c_total = column("total_ms"),
                    c_bytes = column("bytes"), c_status = column("status");
  std::map<std::tuple<std::string, int, int, int>, Group> groups;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    std::vector<std::string> f;
    std::stringstream fields(line);
    for (std::string v; std::getline(fields, v, ',');) f.push_back(v);
    if (f.size() + 1 < header.size())
      throw Error(file + ":" + std::to_string(number) + ": too few fields");
    const auto d = [&](std::size_t i) {
      try {
        return parse_double(f[i]);
      } catch (const Error& e) {
        throw Error(file + ":" + std::to_string(number) + ": " + header[i] + ": " + e.what());
      }
    };
    const int clients = static_cast<int>(d(c_clients)), width = static_cast<int>(d(c_width)),
              height = static_cast<int>(d(c_height));
    Group& g = groups[{f[c_mode], clients, width, height}];
    g.mode = f[c_mode];
    g.clients = clients;
    g.width = width;
    g.height = height;
    g.scheme = static_cast<int>(parse_scheme(f[c_scheme]));
    if (f[c_status] != "ok") {
      ++g.errors;
      continue;
    }
    const int frame = static_cast<int>(d(c_frame));
    if (frame == 0) {
      g.first_total += d(c_total);
      ++g.firsts;
    }
    if (frame >= 0 && frame < warmup_frames) continue;
    if (frame < 0) {
      g.setup += d(c_total);
      g.setup_bytes += d(c_bytes);
      ++g.setups;
      continue;
    }
    ++g.frames;
    g.transfer += d(c_transfer);
    g.render += d(c_render);
    g.queue += d(c_queue);
    g.server += d(c_server);
    g.total += d(c_total);
    g.bytes += d(c_bytes);
    const int client = static_cast<int>(d(c_client));
    const double start = d(c_start), end = start + d(c_total);
    auto [it, fresh] = g.spans.try_emplace(client, start, end);
    if (!fresh) {
      it->second.first = std::min(it->second.first, start);
      it->second.second = std::max(it->second.second, end);
    }
    ++g.frames_of[client];
  }
  std::vector<Group> out;
  for (auto& [key, g] : groups) out.push_back(std::move(g));
  return out;
}

Comparison compare_group(const Group& g, const Parameters& base, int client_cores) {
  Comparison c;
  Parameters p = base;
  model::Scenario s{model::Model::kRemote, g.width, g.height, g.scheme, g.clients, 0, client_cores};
  const double n = std::max(1, g.frames);
  if (g.mode == "local") s.model = model::Model::kLocal;
  if (g.mode == "remote" && g.bytes > 0) {
    p.frame_bits_per_pixel = 8.0 * (g.bytes / n) / (static_cast<double>(g.width) * g.height);
  }
  if (g.mode == "ondemand") {
    s.model = model::Model::kOnDemand;
    p.ondemand_pixels_per_frame = 8.0 * (g.bytes / n) / p.stored_bits_per_pixel;
    p.ondemand_fetches_per_frame = g.bytes > 0 ? 1 : 0;
  }
  c.model = model::predict(p, s);
  if (g.frames > 0) {
    c.transfer_ms = g.transfer / n;
    c.render_ms = (g.mode == "remote" ? g.server : g.render) / n;
    c.queue_ms = g.queue / n;
    c.total_ms = g.total / n;
    c.fps = g.rate();
  }
  if (g.setups > 0) c.setup_ms = g.setup / g.setups;
  return c;
}

int compare(int argc, const char* const* argv) {
  std::string calibration, run;
  int client_cores = 0, warmup_frames = 0;
  po::options_description options(
      "lfmodel compare RUN.csv --calibration FILE\n\n"
      "Model against measurement for a load-generator run: per model, client count and frame\n"
      "size, measured and modelled transfer, render, queue and total time with the relative\n"
      "error |(Y - X) / Y| (Y the model, X the measurement), and the server's "
      "utilisation.\n\noptions");
  auto add = options.add_options();
  add("help,h", "show this help");
  add("run", po::value<std::string>(&run), "frames.csv of lfloadgen");
  add("calibration",
      po::value<std::string>(&calibration)->default_value("out/model/calibration.json"),
      "parameters");
  add("client-cores", po::value<int>(&client_cores)->default_value(0),
      "cores of the one machine that ran all the clients (0: each client had its own)");
  add("warmup-frames", po::value<int>(&warmup_frames)->default_value(0),
      "leave out each client's first frames");
  po::positional_options_description positional;
  positional.add("run", 1);
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm, &positional)) return 0;
  if (run.empty()) throw cli::UsageError("give the run's frames.csv");
  const Parameters base = read_parameters(calibration);
  if (client_cores < 0 || warmup_frames < 0)
    throw cli::UsageError("--client-cores and --warmup-frames cannot be negative");
  const std::vector<Group> groups = read_groups(run, warmup_frames);
  if (groups.empty()) throw Error(run + ": no frames");

  const auto err = [](double model_ms, double measured) {
    const double e = model::relative_error(model_ms, measured);
    return std::isinf(e) ? std::string("-") : fmt::format("{:.0f}%", 100 * e);
  };
  std::cout << fmt::format(
      "{:<9} {:>7} {:>9} | {:>17} {:>5} | {:>17} {:>5} | {:>17} {:>5} | {:>17} {:>5} | {:>6}\n",
      "model", "clients", "size", "transfer ms Y / X", "err", "render ms Y / X", "err",
      "queue ms Y / X", "err", "total ms Y / X", "err", "rho");
  for (const Group& g : groups) {
    if (g.frames == 0 && g.setups == 0) continue;
    const Comparison c = compare_group(g, base, client_cores);
    const model::Prediction& y = c.model;
    if (g.frames > 0) {
      std::cout << fmt::format(
          "{:<9} {:>7} {:>9} | {:>17} {:>5} | {:>17} {:>5} | {:>17} {:>5} | {:>17} {:>5} | "
          "{:>5.2f}{}\n",
          g.mode, g.clients, fmt::format("{}x{}", g.width, g.height),
          fmt::format("{} / {:.2f}", fmt_ms(y.transfer_s), c.transfer_ms),
          err(y.transfer_s * 1e3, c.transfer_ms),
          fmt::format("{} / {:.2f}", fmt_ms(y.render_s), c.render_ms),
          err(y.render_s * 1e3, c.render_ms),
          fmt::format("{} / {:.2f}", fmt_ms(y.queue_s), c.queue_ms),
          err(y.queue_s * 1e3, c.queue_ms),
          fmt::format("{} / {:.2f}", fmt_ms(y.total_s), c.total_ms),
          err(y.total_s * 1e3, c.total_ms), y.rho,
          y.saturated ? " saturated" : (y.rho > 0.8 ? " near saturation" : ""));
    }
    if (g.setups > 0) {
      std::cout << fmt::format(
          "{:<9} {:>7} {:>9}   download: model {} ms, measured {:.1f} ms ({})\n", g.mode, g.clients,
          fmt::format("{}x{}", g.width, g.height), fmt_ms(y.setup_s), c.setup_ms,
          err(y.setup_s * 1e3, c.setup_ms));
    }
    if (g.errors > 0)
      std::cout << fmt::format("{:<9} {:>7} {:>9}   {} failed frames\n", g.mode, g.clients, "",
                               g.errors);
  }
  std::cout << "(Y: model, X: measured means; err: |(Y - X) / Y|; remote render is the server's; "
               "rho: the model's server "
               "utilisation per core in the closed loop)\n";
  return 0;
}

}  // namespace lf::lfmodel
