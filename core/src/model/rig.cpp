#include "mien/model/rig.hpp"

#include <algorithm>

#include <glm/trigonometric.hpp>

namespace mien {

double piecewise_linear(std::span<const std::pair<double, double>> keys, double x) {
  if (keys.empty()) return 0.0;
  if (x <= keys.front().first) return keys.front().second;
  if (x >= keys.back().first) return keys.back().second;
  for (size_t i = 1; i < keys.size(); ++i) {
    if (x <= keys[i].first) {
      const auto [x0, y0] = keys[i - 1];
      const auto [x1, y1] = keys[i];
      return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
    }
  }
  return keys.back().second;
}

void target_weights_into(const FaceModel& model, std::span<const double> parameters, std::span<float> weights) {
  std::fill(weights.begin(), weights.end(), 0.0f);
  for (size_t p = 0; p < model.parameters.size(); ++p)
    for (const MorphDriver& driver : model.parameters[p].morphs)
      weights[size_t(driver.target)] += float(driver.weight_at(parameters[p]));
}

glm::dquat joint_rotation(const FaceModel& model, size_t joint, std::span<const double> parameters) {
  glm::dquat q(1.0, 0.0, 0.0, 0.0);
  for (size_t p = 0; p < model.parameters.size(); ++p)
    for (const RotationDriver& driver : model.parameters[p].rotations)
      if (size_t(driver.joint) == joint && parameters[p] != 0.0)
        q = q * glm::angleAxis(glm::radians(parameters[p] * driver.degrees_per_unit), glm::dvec3(driver.axis));
  return q;
}

}  // namespace mien
