#include "model/cost_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lf::model {

namespace {
constexpr double kInfinity = std::numeric_limits<double>::infinity();
}

double transfer_s(const Link& link, double bits) {
  return 2 * link.latency_s + bits / link.bandwidth_bps;
}

double utilisation(double arrivals_per_s, double service_s) {
  return arrivals_per_s * service_s;
}

double md1_wait_s(double arrivals_per_s, double service_s) {
  const double rho = utilisation(arrivals_per_s, service_s);
  if (rho >= 1) return kInfinity;
  return rho * service_s / (2 * (1 - rho));
}

double thesis_eq_5_15_wait_s(double rho, double service_s) {
  return rho * service_s / (2 - rho);
}

QueueResult server_queue(int clients, double requests_per_client_per_s, double service_s,
                         int cores) {
  QueueResult q;
  const double per_core = clients * requests_per_client_per_s / std::max(1, cores);
  q.rho = utilisation(per_core, service_s);
  q.saturated = q.rho >= 1;
  q.wait_s = md1_wait_s(per_core, service_s);
  return q;
}

ClosedLoopResult closed_loop(int clients, double delay_s, const std::vector<Station>& stations) {
  ClosedLoopResult r;
  r.stations.resize(stations.size());
  double service = 0, bound = 0, seen_bound = 0;
  for (const Station& k : stations) {
    service += k.service_s;
    bound = std::max(bound, clients * k.service_s / std::max(1, k.units));
    seen_bound = std::max(seen_bound, (clients - 1) * k.service_s / std::max(1, k.units));
  }
  // A request finds the queues as the other clients' requests make them (the arrival theorem of
  // closed networks): one client never waits behind itself.
  const auto seen_rate = [&](const Station& k, double t) {
    return (clients - 1) / (std::max(1, k.units) * t);
  };
  const auto waits = [&](double t) {
    double w = 0;
    for (const Station& k : stations)
      w += k.service_s > 0 ? md1_wait_s(seen_rate(k, t), k.service_s) : 0;
    return w;
  };
  double cycle = delay_s + service;
  if (clients > 1 && seen_bound > 0) {
    // f(T) = delay + service + waits(T) - T decreases in T and is infinite at seen_bound: its
    // root above that, by bisection.
    const auto f = [&](double t) { return delay_s + service + waits(t) - t; };
    double lo = seen_bound * (1 + 1e-12), hi = std::max(cycle, bound) * 2;
    while (f(hi) > 0) hi *= 2;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (f(mid) > 0 ? lo : hi) = mid;
    }
    cycle = hi;
  }
  // Never faster than the busiest station can serve them all.
  r.cycle_s = std::max(cycle, bound);
  for (std::size_t i = 0; i < stations.size(); ++i) {
    const Station& k = stations[i];
    if (k.service_s <= 0 || clients <= 0) continue;
    r.stations[i].rho = utilisation(clients / (std::max(1, k.units) * r.cycle_s), k.service_s);
    r.stations[i].wait_s = clients > 1 ? md1_wait_s(seen_rate(k, r.cycle_s), k.service_s) : 0.0;
    // Close to the bound the cycle is set by that station's throughput, not by the clients.
    r.saturated = r.saturated || r.stations[i].rho > 0.95;
  }
  if (r.cycle_s > cycle) {
    // Held at the bound: the queue that brings the cycle there forms at the busiest station.
    std::size_t busiest = 0;
    double others = 0;
    for (std::size_t i = 0; i < stations.size(); ++i) {
      if (clients * stations[i].service_s / std::max(1, stations[i].units) >= bound) busiest = i;
    }
    for (std::size_t i = 0; i < stations.size(); ++i)
      others += i == busiest ? 0 : r.stations[i].wait_s;
    r.stations[busiest].wait_s = std::max(0.0, r.cycle_s - delay_s - service - others);
  }
  return r;
}

std::string to_string(Model m) {
  switch (m) {
    case Model::kLocal:
      return "local";
    case Model::kRemote:
      return "remote";
    case Model::kOnDemand:
      return "ondemand";
  }
  return "?";
}

Prediction predict(const Parameters& p, const Scenario& s) {
  Prediction out;
  const double pixels = static_cast<double>(s.width) * s.height;
  const auto scheme = static_cast<std::size_t>(std::clamp(s.scheme, 0, 3));
  double link_bits = 0, server_service = 0;
  switch (s.model) {
    case Model::kLocal: {
      // eq. 5.6-5.7: the dataset once, then frames rendered by the client.
      const double dataset_pixels = static_cast<double>(p.cameras) * p.image_width * p.image_height;
      out.setup_s = transfer_s(p.link, p.stored_bits_per_pixel * dataset_pixels) +
                    p.client_decode_pixel_s * dataset_pixels;
      out.render_s = render_s(p.client_pixel_s[scheme], pixels);
      break;
    }
    case Model::kRemote: {
      // eq. 5.9: the frame over the link, rendered and encoded by the server, queued there.
      link_bits = p.frame_bits_per_pixel * pixels;
      server_service = render_s(p.server_pixel_s[scheme], pixels) +
                       (p.frame_bits_per_pixel < 24 ? p.server_encode_pixel_s * pixels : 0.0);
      out.transfer_s = transfer_s(p.link, link_bits);
      out.render_s = server_service;
      break;
    }
    case Model::kOnDemand: {
      // eq. 5.10-5.11: the missing camera pixels over the link (one round trip: the requests
      // are pipelined), decoded and interpolated by the client.
      link_bits = p.ondemand_fetches_per_frame > 0
                      ? p.stored_bits_per_pixel * p.ondemand_pixels_per_frame
                      : 0.0;
      out.transfer_s = link_bits > 0 ? transfer_s(p.link, link_bits) : 0.0;
      out.render_s = render_s(p.client_pixel_s[scheme] + p.client_ondemand_pixel_s, pixels) +
                     p.client_decode_pixel_s * p.ondemand_pixels_per_frame;
      break;
    }
  }
  // The shared resources: the server's cores (remote), the link, the clients' machine.
  const double link_s = link_bits / p.link.bandwidth_bps;
  const double client_s = s.model == Model::kRemote ? 0.0 : out.render_s;
  if (s.rate > 0) {
    const QueueResult q = server_queue(s.clients, s.rate, server_service, p.server_cores);
    const QueueResult link = server_queue(s.clients, s.rate, link_s, 1);
    out.queue_s = server_service > 0 ? q.wait_s : 0.0;
    out.rho = q.rho;
    out.transfer_s += link_s > 0 ? link.wait_s : 0.0;
    out.link_rho = link.rho;
    out.saturated = q.saturated || link.saturated;
    if (s.client_cores > 0 && client_s > 0) {
      const QueueResult c = server_queue(s.clients, s.rate, client_s, s.client_cores);
      out.render_s += c.wait_s;
      out.saturated = out.saturated || c.saturated;
    }
  } else {
    // Outside every queue: the round trip, and the clients' own work when each has its machine.
    std::vector<Station> stations = {{server_service, p.server_cores}, {link_s, 1}};
    double delay = out.transfer_s > 0 ? 2 * p.link.latency_s : 0.0;
    if (s.client_cores > 0) {
      stations.push_back({client_s, s.client_cores});
    } else {
      delay += client_s;
    }
    const ClosedLoopResult c = closed_loop(s.clients, delay, stations);
    out.queue_s = c.stations[0].wait_s;
    out.rho = c.stations[0].rho;
    out.transfer_s += c.stations[1].wait_s;
    out.link_rho = c.stations[1].rho;
    // Simulated clients waiting for a core: the wait is in their render time.
    if (s.client_cores > 0) out.render_s += c.stations[2].wait_s;
    out.saturated = c.saturated;
  }
  out.total_s = out.transfer_s + out.render_s + out.queue_s;
  return out;
}

double relative_error(double model, double measured) {
  if (model == 0) return measured == 0 ? 0 : kInfinity;
  return std::abs((model - measured) / model);
}

}  // namespace lf::model
