#include "client/predict.h"

#include "common/error.h"

namespace lf::client {

void ConstantVelocity::observe(Vec3 eye) {
  previous_ = last_;
  last_ = eye;
  ++seen_;
}

std::vector<Vec3> ConstantVelocity::predict(int steps) const {
  std::vector<Vec3> out;
  if (seen_ < 2) return out;
  const Vec3 step = last_ - previous_;
  for (int k = 1; k <= steps; ++k) out.push_back(last_ + step * static_cast<double>(k));
  return out;
}

Kalman::Kalman(double process_noise, double measurement_noise)
    : q_(process_noise), r_(measurement_noise) {}

void Kalman::update(Axis& a, double z) const {
  // Predict one frame: x = F x, P = F P F^T + Q with F = [1 1; 0 1] and Q the discrete white
  // acceleration noise q [1/4 1/2; 1/2 1].
  a.p += a.v;
  const double ppp = a.ppp + 2 * a.ppv + a.pvv + q_ / 4;
  const double ppv = a.ppv + a.pvv + q_ / 2;
  const double pvv = a.pvv + q_;
  // Correct with the observed position: H = [1 0].
  const double s = ppp + r_;
  const double kp = ppp / s, kv = ppv / s;
  const double innovation = z - a.p;
  a.p += kp * innovation;
  a.v += kv * innovation;
  a.ppp = (1 - kp) * ppp;
  a.ppv = (1 - kp) * ppv;
  a.pvv = pvv - kv * ppv;
}

void Kalman::observe(Vec3 eye) {
  const double z[3] = {eye.x, eye.y, eye.z};
  for (int i = 0; i < 3; ++i) {
    Axis& a = axes_[i];
    if (seen_ == 0) {
      a = Axis{z[i], 0, r_, 0, 1};  // position known, velocity unknown
    } else {
      update(a, z[i]);
    }
  }
  ++seen_;
}

std::vector<Vec3> Kalman::predict(int steps) const {
  std::vector<Vec3> out;
  if (seen_ < 2) return out;
  for (int k = 1; k <= steps; ++k) {
    out.push_back(
        {axes_[0].p + k * axes_[0].v, axes_[1].p + k * axes_[1].v, axes_[2].p + k * axes_[2].v});
  }
  return out;
}

PrefetchMode parse_prefetch_mode(const std::string& text) {
  if (text == "none") return PrefetchMode::kNone;
  if (text == "velocity") return PrefetchMode::kVelocity;
  if (text == "kalman") return PrefetchMode::kKalman;
  throw Error("unknown prefetch mode '" + text + "' (none, velocity, kalman)");
}

std::string to_string(PrefetchMode mode) {
  switch (mode) {
    case PrefetchMode::kNone:
      return "none";
    case PrefetchMode::kVelocity:
      return "velocity";
    case PrefetchMode::kKalman:
      return "kalman";
  }
  return "none";
}

std::unique_ptr<Predictor> make_predictor(PrefetchMode mode) {
  switch (mode) {
    case PrefetchMode::kNone:
      return nullptr;
    case PrefetchMode::kVelocity:
      return std::make_unique<ConstantVelocity>();
    case PrefetchMode::kKalman:
      return std::make_unique<Kalman>();
  }
  return nullptr;
}

}  // namespace lf::client
