#include "model/cost_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lf::model {

namespace {
constexpr double kInfinity = std::numeric_limits<double>::infinity();
}

double transfer_s(const Link& link, double bits) { return 2 * link.latency_s + bits / link.bandwidth_bps; }

double utilisation(double arrivals_per_s, double service_s) { return arrivals_per_s * service_s; }

double md1_wait_s(double arrivals_per_s, double service_s) {
  const double rho = utilisation(arrivals_per_s, service_s);
  if (rho >= 1) return kInfinity;
  return rho * service_s / (2 * (1 - rho));
}

double thesis_eq_5_15_wait_s(double rho, double service_s) { return rho * service_s / (2 - rho); }

QueueResult server_queue(int clients, double requests_per_client_per_s, double service_s, int cores) {
  QueueResult q;
  const double per_core = clients * requests_per_client_per_s / std::max(1, cores);
  q.rho = utilisation(per_core, service_s);
  q.saturated = q.rho >= 1;
  q.wait_s = md1_wait_s(per_core, service_s);
  return q;
}

ClosedLoopResult closed_loop(int clients, double other_s, double service_s, int cores) {
  ClosedLoopResult r;
  cores = std::max(1, cores);
  if (service_s <= 0 || clients <= 0) {
    r.cycle_s = other_s;
    return r;
  }
  // The throughput bound: the server cannot complete more than cores / T_s requests a second.
  const double bound = clients * service_s / cores;
  // f(T) = other + W(clients / (cores T)) - T decreases in T; find its root above the point
  // where rho reaches 1 (T = bound), by bisection.
  const auto f = [&](double t) { return other_s + md1_wait_s(clients / (cores * t), service_s) - t; };
  double lo = std::max(bound, 1e-12) * (1 + 1e-12), hi = std::max(other_s, bound) * 2 + service_s;
  while (f(hi) > 0) hi *= 2;
  if (!(f(lo) > 0)) {
    // Even an almost saturated server would answer faster than other_s allows: not saturated.
    lo = bound;
  }
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) > 0 ? lo : hi) = mid;
  }
  r.cycle_s = hi;
  r.rho = clients * service_s / (cores * r.cycle_s);
  r.wait_s = md1_wait_s(clients / (cores * r.cycle_s), service_s);
  // Close to the bound the cycle is set by the server's throughput, not by the clients.
  r.saturated = r.rho > 0.95;
  return r;
}

std::string to_string(Model m) {
  switch (m) {
    case Model::kLocal: return "local";
    case Model::kRemote: return "remote";
    case Model::kOnDemand: return "ondemand";
  }
  return "?";
}

Prediction predict(const Parameters& p, const Scenario& s) {
  Prediction out;
  const double pixels = static_cast<double>(s.width) * s.height;
  const auto scheme = static_cast<std::size_t>(std::clamp(s.scheme, 0, 3));
  switch (s.model) {
    case Model::kLocal: {
      // eq. 5.6-5.7: the dataset once, then frames rendered by the client.
      const double dataset_pixels = static_cast<double>(p.cameras) * p.image_width * p.image_height;
      out.setup_s = transfer_s(p.link, p.stored_bits_per_pixel * dataset_pixels) + p.client_decode_pixel_s * dataset_pixels;
      out.render_s = render_s(p.client_pixel_s[scheme], pixels);
      break;
    }
    case Model::kRemote: {
      // eq. 5.9: the frame over the link, rendered and encoded by the server, queued there.
      out.transfer_s = transfer_s(p.link, p.frame_bits_per_pixel * pixels);
      const double service = render_s(p.server_pixel_s[scheme], pixels) +
                             (p.frame_bits_per_pixel < 24 ? p.server_encode_pixel_s * pixels : 0.0);
      out.render_s = service;
      if (s.rate > 0) {
        const QueueResult q = server_queue(s.clients, s.rate, service, p.server_cores);
        out.queue_s = q.wait_s;
        out.rho = q.rho;
        out.saturated = q.saturated;
      } else {
        const ClosedLoopResult c = closed_loop(s.clients, out.transfer_s + service, service, p.server_cores);
        out.queue_s = c.wait_s;
        out.rho = c.rho;
        out.saturated = c.saturated;
      }
      break;
    }
    case Model::kOnDemand: {
      // eq. 5.10-5.11: the missing camera pixels over the link (one round trip: the requests
      // are pipelined), decoded and interpolated by the client.
      out.transfer_s = p.ondemand_fetches_per_frame > 0
                           ? transfer_s(p.link, p.stored_bits_per_pixel * p.ondemand_pixels_per_frame)
                           : 0.0;
      out.render_s = render_s(p.client_pixel_s[scheme], pixels) + p.client_decode_pixel_s * p.ondemand_pixels_per_frame;
      break;
    }
  }
  out.total_s = out.transfer_s + out.render_s + out.queue_s;
  return out;
}

double relative_error(double model, double measured) {
  if (model == 0) return measured == 0 ? 0 : kInfinity;
  return std::abs((model - measured) / model);
}

}  // namespace lf::model
