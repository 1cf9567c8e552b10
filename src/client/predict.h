// Where the user goes next: predictors of the next viewpoints from the navigation history, for
// prefetching (the thesis's future work, section 7.1.2). Positions are eye positions, one
// observation per frame; predictions are for the next frames.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/vec3.h"

namespace lf::client {

class Predictor {
 public:
  virtual ~Predictor() = default;
  virtual void observe(Vec3 eye) = 0;
  // The eye positions expected 1..steps frames ahead; empty until there is enough history.
  virtual std::vector<Vec3> predict(int steps) const = 0;
};

// The last step repeated: p + k (p - p_prev).
class ConstantVelocity final : public Predictor {
 public:
  void observe(Vec3 eye) override;
  std::vector<Vec3> predict(int steps) const override;

 private:
  Vec3 last_, previous_;
  int seen_ = 0;
};

// A Kalman filter per axis over position and velocity (constant-velocity model with white
// acceleration noise), so one jittery step does not swing the prediction as it does above.
class Kalman final : public Predictor {
 public:
  // process_noise: variance of the acceleration per frame^2; measurement_noise: variance of
  // an observed position (both in scene units squared).
  explicit Kalman(double process_noise = 1e-4, double measurement_noise = 1e-6);
  void observe(Vec3 eye) override;
  std::vector<Vec3> predict(int steps) const override;

 private:
  struct Axis {
    double p = 0, v = 0;               // state
    double ppp = 1, ppv = 0, pvv = 1;  // covariance (symmetric)
  };
  void update(Axis& a, double z) const;
  double q_, r_;
  Axis axes_[3];
  int seen_ = 0;
};

enum class PrefetchMode { kNone, kVelocity, kKalman };
PrefetchMode parse_prefetch_mode(const std::string& text);  // none, velocity, kalman
std::string to_string(PrefetchMode mode);
std::unique_ptr<Predictor> make_predictor(PrefetchMode mode);  // null for kNone

}  // namespace lf::client
