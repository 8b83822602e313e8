// What a model's rig makes of a set of parameter values: the one place its rules are evaluated.
// Deformation (mien/model/deform.hpp), the glTF export's weights and joint rotations, and the ARKit
// mapping's curves all call these, so that an exported or mapped face moves exactly as the
// rendered one.
#pragma once

#include <span>
#include <utility>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "mien/model/face_model.hpp"

namespace mien {

// A piecewise-linear curve through `keys` (x ascending), held flat outside them; 0 without keys.
double piecewise_linear(std::span<const std::pair<double, double>> keys, double x);

// Each morph target's weight for `parameters`: the sum of its drivers' curves. `weights` has
// one slot per target.
void target_weights_into(const FaceModel& model, std::span<const double> parameters, std::span<float> weights);

// A joint's rotation in its rest frame for `parameters`: its drivers' rotations multiplied in
// parameter order (the identity when none turns it).
glm::dquat joint_rotation(const FaceModel& model, size_t joint, std::span<const double> parameters);

}  // namespace mien
