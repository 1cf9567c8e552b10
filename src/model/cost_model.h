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

namespace lf::model {

struct Link {
  double latency_s = 0;      // L, one way
  double bandwidth_bps = 0;  // B
};

// T_transfer for `bits` over the link: 2L + bits / B.
double transfer_s(const Link& link, double bits);
// T_render for `pixels` at `pixel_s` seconds per pixel.
inline double render_s(double pixel_s, double pixels) { return pixel_s * pixels; }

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
QueueResult server_queue(int clients, double requests_per_client_per_s, double service_s, int cores);

// A closed loop: each of `clients` clients sends its next request when the last is answered,
// taking `other_s` per cycle outside the server queue (its transfer, its own rendering, the
// service itself). The cycle time T solves T = other_s + W(lambda = clients / (cores T)); past
// saturation the server's throughput bounds it: T = clients T_s / cores.
struct ClosedLoopResult {
  double cycle_s = 0;
  double wait_s = 0;
  double rho = 0;
  bool saturated = false;
};
ClosedLoopResult closed_loop(int clients, double other_s, double service_s, int cores);

// What the model needs to know about the machine, the link, the dataset and the renderer
// (measured by `lfmodel calibrate`).
struct Parameters {
  Link link;
  std::array<double, 4> client_pixel_s{};  // C_r on the client, per scheme (nearest, uv, st, quadrilinear)
  std::array<double, 4> server_pixel_s{};  // C_r on the server, per scheme
  double server_encode_pixel_s = 0;        // JPEG encoding of a frame, per pixel
  double frame_bits_per_pixel = 24;        // C_i of a remote frame: 24 raw, or JPEG as measured
  double stored_bits_per_pixel = 24;       // C_i of the dataset as stored (JPEG tiles)
  double client_decode_pixel_s = 0;        // decoding stored images, per pixel
  int server_cores = 1;
  int cameras = 256;                       // U V
  int image_width = 256, image_height = 256;  // S, T of the dataset
  double ondemand_pixels_per_frame = 0;    // camera pixels an on-demand frame fetches on average (I_r S T)
  double ondemand_fetches_per_frame = 0;   // requests per on-demand frame
};

enum class Model { kLocal, kRemote, kOnDemand };
std::string to_string(Model m);

struct Prediction {
  double transfer_s = 0, render_s = 0, queue_s = 0, total_s = 0;
  double setup_s = 0;  // local: the whole-dataset download, once
  double rho = 0;
  bool saturated = false;
  double fps() const { return total_s > 0 ? 1.0 / total_s : 0; }
};

struct Scenario {
  Model model = Model::kRemote;
  int width = 256, height = 256;  // output frame
  int scheme = 1;
  int clients = 1;
  // Requests per client per second; 0: a closed loop (each client as fast as it can).
  double rate = 0;
};

// One frame of `scenario` under `p`. Remote frames queue for the server's render; on-demand
// fetches and local downloads queue for the server's (small) sending work, which the model
// takes as zero service, so their queue time is zero.
Prediction predict(const Parameters& p, const Scenario& scenario);

// |(Y - X) / Y|: the thesis's relative error of a measurement X against the model's Y.
double relative_error(double model, double measured);

}  // namespace lf::model
