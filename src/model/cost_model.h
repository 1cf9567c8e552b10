// The cost model of the thesis's chapter 5 for the three transmission models, with its
// equations in one place for every tool: per frame
//   T_total = T_transfer + T_render + T_queue
//   T_transfer = 2L + C_i D / B          (eq. 5.3: D the pixels moved, C_i bits per pixel)
//   T_render   = C_r S T                 (eq. 5.2: C_r seconds per output pixel)
//   T_queue    = rho T_s / (2 (1 - rho)) (eq. 5.4, M/D/1), rho = lambda T_s per core (eq. 5.5)
// The thesis's eq. 5.15 divides by (2 - rho); that is not the M/D/1 waiting time, so this
// model uses the standard formula (docs/results.md). Units: seconds, bits, bits per second.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace lf::model {

struct Link {
  double latency_s = 0;      // L, one way
  double bandwidth_bps = 0;  // B
};

// T_transfer for `bits` over the link: 2L + bits / B.
double transfer_s(const Link& link, double bits);
// T_render for `pixels` at `pixel_s` seconds per pixel.
inline double render_s(double pixel_s, double pixels) {
  return pixel_s * pixels;
}

// The M/D/1 queue of one server core: utilisation and mean wait in the queue (not counting
// service). `arrivals_per_s` is the rate at that core.
double utilisation(double arrivals_per_s, double service_s);
// Infinite when rho >= 1: the queue grows without bound.
double md1_wait_s(double arrivals_per_s, double service_s);
// The thesis's eq. 5.15 as printed, rho T_s / (2 - rho): kept only to show the difference.
double thesis_eq_5_15_wait_s(double rho, double service_s);

// A server of `cores` cores, requests spread evenly over them (as lfserver spreads connections).
struct QueueResult {
  double rho = 0;     // per core
  double wait_s = 0;  // infinite when saturated
  bool saturated = false;
};
QueueResult server_queue(int clients, double requests_per_client_per_s, double service_s,
                         int cores);

// A resource each client's cycle passes through once, as an M/D/1 queue per unit: the server's
// cores (service: a frame's render), the link (service: a frame's bits / B, one unit), or the
// cores of one machine on which the clients are simulated (service: a client's frame work).
struct Station {
  double service_s = 0;
  int units = 1;  // requests spread evenly over them
};
struct StationLoad {
  double rho = 0;     // per unit
  double wait_s = 0;  // in its queue, not counting service
};

// A closed loop: each of `clients` clients starts its next cycle when the last ends; a cycle is
// `delay_s` outside every queue (latency) plus, at each station, its service and its wait. The
// cycle time T solves T = delay + sum_k (S_k + W_k(lambda_k = clients / (units_k T))); it is
// never shorter than the busiest station's throughput bound, clients S_k / units_k, which it
// approaches once that station saturates.
struct ClosedLoopResult {
  double cycle_s = 0;
  std::vector<StationLoad> stations;  // as given
  bool saturated = false;             // some station's rho above 0.95
};
ClosedLoopResult closed_loop(int clients, double delay_s, const std::vector<Station>& stations);

// What the model needs to know about the machine, the link, the dataset and the renderer
// (measured by `lfmodel calibrate`).
struct Parameters {
  Link link;
  std::array<double, 4>
      client_pixel_s{};  // C_r on the client, per scheme (nearest, uv, st, quadrilinear)
  std::array<double, 4> server_pixel_s{};  // C_r on the server, per scheme
  double server_encode_pixel_s = 0;        // JPEG encoding of a frame, per pixel
  double frame_bits_per_pixel = 24;        // C_i of a remote frame: 24 raw, or JPEG as measured
  double stored_bits_per_pixel = 24;       // C_i of the dataset as stored (JPEG tiles)
  double client_decode_pixel_s = 0;        // decoding stored images, per pixel
  int server_cores = 1;
  int cameras = 256;                          // U V
  int image_width = 256, image_height = 256;  // S, T of the dataset
  double ondemand_pixels_per_frame =
      0;  // camera pixels an on-demand frame fetches on average (I_r S T)
  double ondemand_fetches_per_frame = 0;  // requests per on-demand frame
  // An on-demand frame's own work per output pixel beyond rendering and decoding: the footprints
  // of the frame and of its prefetched predictions, and the cache's bookkeeping.
  double client_ondemand_pixel_s = 0;
};

enum class Model { kLocal, kRemote, kOnDemand };
std::string to_string(Model m);

struct Prediction {
  double transfer_s = 0;  // including the wait for a link other clients share
  double render_s = 0;    // remote: the server's; otherwise the client's
  double queue_s = 0;     // at the server
  double total_s = 0;
  double setup_s = 0;      // local: the whole-dataset download, once
  double rho = 0;          // the server's, per core
  double link_rho = 0;     // the link's
  bool saturated = false;  // the server, the link or the clients' cores
  double fps() const { return total_s > 0 ? 1.0 / total_s : 0; }
};

struct Scenario {
  Model model = Model::kRemote;
  int width = 256, height = 256;  // output frame
  int scheme = 1;
  int clients = 1;
  // Requests per client per second; 0: a closed loop (each client as fast as it can).
  double rate = 0;
  // Cores of the one machine that runs all the clients (a load generator); 0: each client has
  // a machine of its own, as in the thesis's testbed.
  int client_cores = 0;
};

// One frame of `scenario` under `p`. Remote frames queue for the server's render; on-demand
// fetches and local downloads queue for the server's (small) sending work, which the model
// takes as zero service, so their queue time is zero. Every client's transfers share the link
// (an M/D/1 queue of its own), and with client_cores the clients' own work shares those cores.
Prediction predict(const Parameters& p, const Scenario& scenario);

// |(Y - X) / Y|: the thesis's relative error of a measurement X against the model's Y.
double relative_error(double model, double measured);

}  // namespace lf::model
