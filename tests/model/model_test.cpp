#include "model/cost_model.h"

#include <cmath>

#include "testing/testing.h"

namespace lf::model {
namespace {

TEST_CASE("the thesis's parameters reproduce the communication column of its Table 5.3") {
  // L = 0.675 ms, B = 97.5 Mb/s with the thesis's binary megabits (2^20 bits), 8 bits per pixel.
  const Link link{0.675e-3, 97.5 * 1024 * 1024};
  const double expected_ms[] = {2.63, 6.48, 21.86, 33.40};
  const int sizes[] = {128, 256, 512, 640};
  for (int i = 0; i < 4; ++i) {
    CAPTURE(sizes[i]);
    const double ms = 1e3 * transfer_s(link, 8.0 * sizes[i] * sizes[i]);
    CHECK(std::abs(ms - expected_ms[i]) < 0.005);
  }
  // And through predict(), as a one-client remote frame with 8-bit pixels.
  Parameters p;
  p.link = link;
  p.frame_bits_per_pixel = 8;
  const Prediction r = predict(p, {Model::kRemote, 512, 512, 1, 1, 0});
  CHECK(1e3 * r.transfer_s == doctest::Approx(21.86).epsilon(1e-3));
}

TEST_CASE("M/D/1 waiting time") {
  // rho = 0.5: W = 0.5 T_s / (2 * 0.5) = T_s / 2.
  CHECK(md1_wait_s(50, 0.01) == doctest::Approx(0.005));
  CHECK(utilisation(50, 0.01) == doctest::Approx(0.5));
  CHECK(md1_wait_s(0, 0.01) == 0);
  CHECK(std::isinf(md1_wait_s(100, 0.01)));
  CHECK(std::isinf(md1_wait_s(150, 0.01)));
  // rho = 0.9: 0.9 * 0.01 / 0.2 = 0.045.
  CHECK(md1_wait_s(90, 0.01) == doctest::Approx(0.045));
  // The thesis's eq. 5.15 differs: at rho = 0.9 it gives 0.9 * 0.01 / 1.1.
  CHECK(thesis_eq_5_15_wait_s(0.9, 0.01) == doctest::Approx(0.9 * 0.01 / 1.1));
}

TEST_CASE("requests spread over the server's cores") {
  const QueueResult one = server_queue(8, 10, 0.005, 1);
  CHECK(one.rho == doctest::Approx(0.4));
  const QueueResult two = server_queue(8, 10, 0.005, 2);
  CHECK(two.rho == doctest::Approx(0.2));
  CHECK(two.wait_s < one.wait_s);
  CHECK(server_queue(40, 10, 0.005, 1).saturated);
}

TEST_CASE(
    "a closed loop settles where the cycle and the queue agree, and saturates at the throughput "
    "bound") {
  const std::vector<Station> server = {{0.005, 2}};
  // One client never queues behind itself.
  const ClosedLoopResult solo = closed_loop(1, 0.015, server);
  CHECK(solo.cycle_s == doctest::Approx(0.02));
  CHECK(solo.stations[0].wait_s == 0);
  CHECK(solo.stations[0].rho == doctest::Approx(0.005 / 2 / 0.02));
  for (const int clients : {2, 8, 32, 128}) {
    CAPTURE(clients);
    const ClosedLoopResult r = closed_loop(clients, 0.015, server);
    // The fixed point: T = delay + S + W, W what the other N - 1 clients' requests make; or, at
    // saturation, the throughput bound.
    if (!r.saturated) {
      CHECK(
          r.cycle_s ==
          doctest::Approx(0.02 + md1_wait_s((clients - 1) / (2 * r.cycle_s), 0.005)).epsilon(1e-6));
    }
    CHECK(r.cycle_s == doctest::Approx(0.02 + r.stations[0].wait_s).epsilon(1e-6));
    CHECK(r.stations[0].rho <= 1 + 1e-9);
    // Never faster than the server can serve them all.
    CHECK(r.cycle_s >= clients * 0.005 / 2);
  }
  const ClosedLoopResult many = closed_loop(128, 0.015, server);
  CHECK(many.saturated);
  CHECK(many.cycle_s == doctest::Approx(128 * 0.005 / 2).epsilon(0.05));
  CHECK_FALSE(closed_loop(2, 0.015, server).saturated);
}

TEST_CASE("in a closed loop through several stations the busiest one bounds the cycle") {
  // A server of two cores (5 ms a request) and a link (20 ms a frame): the link saturates first.
  const std::vector<Station> stations = {{0.005, 2}, {0.020, 1}};
  const ClosedLoopResult one = closed_loop(1, 0.001, stations);
  CHECK(one.cycle_s == doctest::Approx(0.026));
  CHECK_FALSE(one.saturated);
  // Two clients already keep the link busy: one's transfer overlaps the other's 6 ms elsewhere.
  const ClosedLoopResult two = closed_loop(2, 0.001, stations);
  CHECK(two.cycle_s == doctest::Approx(0.040));
  CHECK(two.stations[0].wait_s + two.stations[1].wait_s == doctest::Approx(0.014));
  CHECK(two.stations[0].wait_s < two.stations[1].wait_s);
  const ClosedLoopResult many = closed_loop(32, 0.001, stations);
  CHECK(many.saturated);
  CHECK(many.stations[1].rho > 0.95);
  CHECK(many.stations[0].rho < 0.2);
  CHECK(many.cycle_s == doctest::Approx(32 * 0.020).epsilon(0.05));
  // A station with no service takes no time and never queues.
  const ClosedLoopResult idle = closed_loop(8, 0.01, {{0, 1}});
  CHECK(idle.cycle_s == doctest::Approx(0.01));
  CHECK(idle.stations[0].wait_s == 0);
}

TEST_CASE("clients share the link, and simulated clients share their machine's cores") {
  Parameters p;
  p.link = {0.675e-3, 97.5e6};
  p.frame_bits_per_pixel = 8;
  p.client_pixel_s = {1e-8, 2e-8, 3e-8, 4e-8};
  p.server_pixel_s = p.client_pixel_s;
  p.server_cores = 2;
  Scenario s{Model::kRemote, 512, 512, 1, 1, 0};
  const Prediction one = predict(p, s);
  const double frame_s = p.frame_bits_per_pixel * 512 * 512 / p.link.bandwidth_bps;
  CHECK(one.transfer_s >= 2 * p.link.latency_s + frame_s);
  s.clients = 16;
  const Prediction sixteen = predict(p, s);
  // Sixteen frames in turn over one link: each client waits for the others' frames.
  CHECK(sixteen.link_rho > 0.95);
  CHECK(sixteen.saturated);
  CHECK(sixteen.total_s == doctest::Approx(16 * frame_s).epsilon(0.05));
  // Local frames cross no link; on one machine of two cores 16 clients render in turn.
  Scenario local{Model::kLocal, 512, 512, 1, 16, 0};
  const double alone = predict(p, local).render_s;
  CHECK(alone == doctest::Approx(p.client_pixel_s[1] * 512 * 512));
  local.client_cores = 2;
  const Prediction shared = predict(p, local);
  CHECK(shared.saturated);
  CHECK(shared.total_s == doctest::Approx(16 * alone / 2).epsilon(0.05));
}

TEST_CASE("the three models: what each moves and where each renders") {
  Parameters p;
  p.link = {0.001, 100e6};
  p.client_pixel_s = {1e-9, 2e-9, 3e-9, 4e-9};
  p.server_pixel_s = {1e-9, 2e-9, 3e-9, 4e-9};
  p.frame_bits_per_pixel = 24;
  p.stored_bits_per_pixel = 2;
  p.cameras = 256;
  p.image_width = p.image_height = 256;
  p.ondemand_pixels_per_frame = 10000;
  p.ondemand_fetches_per_frame = 3;
  const Prediction local = predict(p, {Model::kLocal, 512, 512, 1, 1, 0});
  CHECK(local.transfer_s == 0);
  CHECK(local.setup_s == doctest::Approx(0.002 + 2.0 * 256 * 256 * 256 / 100e6));
  CHECK(local.render_s == doctest::Approx(2e-9 * 512 * 512));
  const Prediction remote = predict(p, {Model::kRemote, 512, 512, 1, 1, 0});
  CHECK(remote.transfer_s == doctest::Approx(0.002 + 24.0 * 512 * 512 / 100e6));
  CHECK(remote.render_s == doctest::Approx(2e-9 * 512 * 512));
  const Prediction ondemand = predict(p, {Model::kOnDemand, 512, 512, 1, 1, 0});
  CHECK(ondemand.transfer_s == doctest::Approx(0.002 + 2.0 * 10000 / 100e6));
  CHECK(ondemand.total_s == doctest::Approx(ondemand.transfer_s + ondemand.render_s));
  // More remote clients queue; local and on-demand frames do not.
  const Prediction crowd = predict(p, {Model::kRemote, 512, 512, 1, 64, 0});
  CHECK(crowd.queue_s > 0);
  CHECK(crowd.total_s > remote.total_s);
  CHECK(predict(p, {Model::kOnDemand, 512, 512, 1, 64, 0}).queue_s == 0);
}

TEST_CASE("relative error as the thesis defines it") {
  CHECK(relative_error(5.43, 5.6) == doctest::Approx(0.0313).epsilon(0.01));
  CHECK(relative_error(101.70, 97.2) == doctest::Approx(0.0442).epsilon(0.01));
}

}  // namespace
}  // namespace lf::model
