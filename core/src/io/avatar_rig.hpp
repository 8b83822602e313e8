// An uploaded avatar's rig (mien/io/avatar.hpp): the reference model's parameters, each driving
// the avatar's morph targets and bones that mean the same. The avatar reader (avatar.cpp) finds
// the parts; this derives what drives them, by the names the field uses.
#pragma once

#include <array>
#include <map>
#include <string>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/model/face_model.hpp"

namespace mien::io {

// The bones Mien's joints stand for, parents first: the neck above the head, the jaw and eyes
// below it. kAvatarJointNames are the joints' names in the model.
enum AvatarRole : int { kNeck, kHead, kJaw, kLeftEye, kRightEye, kRoleCount };
inline constexpr const char* kAvatarJointNames[kRoleCount] = {"neck", "head", "jaw", "eye_l", "eye_r"};

// What the avatar reader found to rig.
struct AvatarParts {
  std::array<int, kRoleCount> joint_of_role{};  // the model's joint for each role, −1 when the file has no such bone
  std::map<std::string, int> target_by_name;    // the model's morph targets, by lower-case name
  std::vector<std::string> bone_names;          // the file's named nodes that are not meshes, for the error
};

// Gives `model` the parameters of `reference` (names, ranges, groups) and drives them: ARKit's
// 52 shapes through the ARKit mapping, else Oculus visemes and VRM expressions for the mouth, lids,
// smile and gaze; the reference's bone turns on the avatar's bones of the same role; and, when
// the avatar has an Oculus viseme for every sound, a parameter per viseme shape for speech. An
// invalid_input error, naming what was looked for and what was found, when nothing is driven.
Status derive_avatar_rig(FaceModel& model, const FaceModel& reference, const AvatarParts& parts);

}  // namespace mien::io
