// Arms an avatar file leaves raised (a T- or A-pose, as Ready Player Me, Mixamo and VRM files
// stand at rest) lowered to hang at the sides, so a talking head is not framed between two
// outstretched arms: each upper arm, with what hangs below it, turns about its shoulder joint.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "mien/model/face_model.hpp"

namespace mien::io {

// Arms raised at least this far from hanging straight down are lowered to kRelaxedArmDegrees.
inline constexpr float kRaisedArmDegrees = 30.0f;
inline constexpr float kRelaxedArmDegrees = 12.0f;

// The node of each upper arm (left, right; −1 for none), from the VRM humanoid's when given
// (`vrm`), else from the node names (`keys`: bone_key of each node's name).
std::array<int, 2> find_upper_arms(const std::vector<std::string>& keys, std::array<int, 2> vrm);

// Lowers each raised upper arm of `arms` in `global` (the nodes' rest transforms, changed in
// place for the arm and every node below it) and says what it turned.
std::vector<RestRotation> relax_arms(const std::array<int, 2>& arms, const std::vector<std::string>& names,
                                     const std::vector<std::string>& keys, const std::vector<int>& parent,
                                     std::vector<glm::mat4>& global);

}  // namespace mien::io
