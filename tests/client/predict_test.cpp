#include "client/predict.h"

#include <cmath>
#include <random>

#include "common/error.h"
#include "testing/testing.h"

namespace lf::client {
namespace {

TEST_CASE("constant velocity extrapolates a straight line exactly") {
  ConstantVelocity p;
  CHECK(p.predict(2).empty());
  p.observe({0, 0, 4});
  CHECK(p.predict(2).empty());
  p.observe({0.1, -0.05, 4});
  const auto next = p.predict(3);
  REQUIRE(next.size() == 3);
  CHECK(next[0].x == doctest::Approx(0.2));
  CHECK(next[2].y == doctest::Approx(-0.2));
}

TEST_CASE("the Kalman filter learns a steady motion and resists jitter better than the last step") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> jitter(0, 0.002);
  Kalman kalman(1e-6, 4e-6);
  ConstantVelocity velocity;
  double kalman_error = 0, velocity_error = 0;
  int n = 0;
  for (int i = 0; i < 200; ++i) {
    const Vec3 truth{0.01 * i, -0.004 * i, 4};
    const Vec3 seen = truth + Vec3{jitter(rng), jitter(rng), 0};
    kalman.observe(seen);
    velocity.observe(seen);
    if (i >= 20 && i < 199) {
      const Vec3 future{0.01 * (i + 1), -0.004 * (i + 1), 4};
      kalman_error += length(kalman.predict(1)[0] - future);
      velocity_error += length(velocity.predict(1)[0] - future);
      ++n;
    }
  }
  kalman_error /= n;
  velocity_error /= n;
  MESSAGE("mean one-step error: kalman " << kalman_error << ", constant velocity "
                                         << velocity_error);
  CHECK(kalman_error < 0.6 * velocity_error);
  CHECK(kalman_error < 0.004);
}

TEST_CASE("prefetch modes by name") {
  CHECK(parse_prefetch_mode("kalman") == PrefetchMode::kKalman);
  CHECK(to_string(PrefetchMode::kVelocity) == "velocity");
  CHECK(make_predictor(PrefetchMode::kNone) == nullptr);
  CHECK_THROWS_AS(parse_prefetch_mode("psychic"), Error);
}

}  // namespace
}  // namespace lf::client
