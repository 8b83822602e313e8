// glTF 2.0 out: the head and an animation as one binary glTF (.glb) that engines and DCC tools
// play: every surface as a primitive with its material and embedded texture, a morph target per
// morph of the rig (named in mesh.extras.targetNames), the skin (the model's joints), and the
// animation as morph `weights` and joint `rotation` channels. docs/interchange.md tells which
// channel is written exactly (CUBICSPLINE, LINEAR, STEP at the keys) and which is sampled.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mien/animation/animation.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/base/error.hpp"
#include "mien/model/face_model.hpp"
#include "mien/model/parameters.hpp"

namespace mien {

// A sampled channel holds one key per animation frame; this bounds what one export may hold
// (two hours at 30 fps).
inline constexpr long kMaxGlbSamples = 216000;

struct GlbOptions {
  double from = 0.0;  // the animation's frames, inclusive; time 0 of the glTF animation is `from`
  double to = -1.0;   // < 0: the animation's last frame
  // The rest pose the file had (an avatar's arms raised as it left them) instead of the one Mien
  // shows (FaceModel::rest_pose: raised arms lowered). Nothing changes for a model without one.
  bool file_rest_pose = false;
};

// How one channel was written, for the report in animations[0].extras.mien and for tests.
struct GlbChannel {
  std::string node;           // "face" (weights) or a joint's name
  std::string path;           // "weights" or "rotation"
  std::string interpolation;  // "CUBICSPLINE", "LINEAR" or "STEP"
  bool sampled = false;       // one key per frame (not exact between frames)
  std::string reason;         // why this form
  size_t keys = 0;
};

struct GlbFile {
  std::vector<uint8_t> bytes;
  std::vector<GlbChannel> channels;  // empty when nothing moves (the pose is in the mesh and nodes)
};

// `base` is what parameters without keys hold; speech clips layer over the keys with `lipsync`
// (or the model's shared rig when it is null), as AnimationClip samples them.
Result<GlbFile> export_glb(const FaceModel& model, const Animation& animation, const ParameterValues& base,
                           const GlbOptions& options = {}, const LipSync* lipsync = nullptr);

}  // namespace mien
