// Shared by the benchmarks: the default model and a large model with the same rig.
#pragma once

#include <memory>

#include "mien/animation/animation.hpp"
#include "mien/model/face_model.hpp"
#include "mien/model/parameters.hpp"

namespace mien::bench {

std::shared_ptr<const FaceModel> default_model();
// `copies` copies of the default head side by side, every copy rigged like the original
// (its morph targets, joints and weights): 30 copies ≈ 100 000 vertices.
std::shared_ptr<const FaceModel> tiled_model(int copies);
// A busy pose: every kind of driver active (morphs, in-betweens, jaw, eyes, head).
ParameterValues busy_pose(const FaceModel& model);
// 100 keys three frames apart, every parameter held by every key, values swinging across each
// range: what the sampling benchmarks sample.
Animation hundred_keys(const FaceModel& model, Interpolation interpolation);

}  // namespace mien::bench
