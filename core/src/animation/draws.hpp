// What the layers that make motion up (idle life, the speaker's behaviour) share: seeded random
// draws, easing, and a gaze parameter's degrees.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

#include "mien/model/face_model.hpp"

namespace mien::motion {

inline constexpr double kTau = 2.0 * std::numbers::pi;

// Random numbers that are the same on every platform for a seed: std::mt19937's output is fixed
// by the standard, its distributions are not, so these are drawn by hand.
class Draws {
 public:
  Draws(uint32_t seed, uint32_t stream) : engine_(seed * 0x9E3779B9u + stream * 0x85EBCA6Bu + 1u) {}
  double uniform() { return (double(engine_() >> 5) + 0.5) / double(1u << 27); }  // in (0, 1)
  double normal() {
    const double u = uniform(), v = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(kTau * v);
  }
  // Log-normal about `median`, `spread` the standard deviation of its logarithm.
  double log_normal(double median, double spread) { return median * std::exp(spread * normal()); }

 private:
  std::mt19937 engine_;
};

inline double ease(double t) {  // 0 → 1 with zero slope at both ends
  return 0.5 - 0.5 * std::cos(std::numbers::pi * std::clamp(t, 0.0, 1.0));
}

// Degrees per unit of a parameter that turns something (the gaze), or `fallback`.
inline double degrees_per_unit(const FaceModel& model, int parameter, double fallback) {
  if (parameter < 0) return fallback;
  for (const RotationDriver& r : model.parameters[size_t(parameter)].rotations)
    if (r.degrees_per_unit != 0.0) return std::abs(r.degrees_per_unit);
  return fallback;
}

}  // namespace mien::motion
