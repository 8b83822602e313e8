#include "bench_support.hpp"

#include <cmath>
#include <stdexcept>

namespace mien::bench {

std::shared_ptr<const FaceModel> default_model() {
  static const auto model = [] {
    auto loaded = FaceModel::load(default_face_path());
    if (!loaded.ok()) throw std::runtime_error(loaded.error().message);
    return *loaded;
  }();
  return model;
}

std::shared_ptr<const FaceModel> tiled_model(int copies) {
  const FaceModel& base = *default_model();
  auto tiled = std::make_shared<FaceModel>();
  tiled->name = base.name + " x" + std::to_string(copies);
  tiled->joints = base.joints;
  tiled->parameters = base.parameters;
  tiled->skin_color = base.skin_color;
  tiled->targets.resize(base.targets.size());
  for (size_t t = 0; t < base.targets.size(); ++t) tiled->targets[t].name = base.targets[t].name;
  for (int c = 0; c < copies; ++c) {
    const auto offset = uint32_t(tiled->rest_positions.size());
    const glm::vec3 shift(float(c % 6) * 20.0f, float(c / 6) * 25.0f, 0.0f);
    for (const glm::vec3& p : base.rest_positions) tiled->rest_positions.push_back(p + shift);
    tiled->uvs.insert(tiled->uvs.end(), base.uvs.begin(), base.uvs.end());
    tiled->joint_indices.insert(tiled->joint_indices.end(), base.joint_indices.begin(), base.joint_indices.end());
    tiled->joint_weights.insert(tiled->joint_weights.end(), base.joint_weights.begin(), base.joint_weights.end());
    for (uint32_t g : base.normal_group) tiled->normal_group.push_back(g + offset);
    for (uint32_t i : base.indices) tiled->indices.push_back(i + offset);
    for (size_t t = 0; t < base.targets.size(); ++t) {
      for (uint32_t v : base.targets[t].vertices) tiled->targets[t].vertices.push_back(v + offset);
      tiled->targets[t].deltas.insert(tiled->targets[t].deltas.end(), base.targets[t].deltas.begin(),
                                      base.targets[t].deltas.end());
    }
  }
  tiled->finalize();
  return tiled;
}

ParameterValues busy_pose(const FaceModel& model) {
  auto values = apply_named_values(model, default_parameters(model),
                                   {{"yangle", 20},
                                    {"xangle", -5},
                                    {"jawangle", 12},
                                    {"smile", 0.6},
                                    {"lipwidth", 0.3},
                                    {"eyebrow", 0.4},
                                    {"eyelid", 0.6},
                                    {"gazewidth", 0.3},
                                    {"pupil", 0.7}});
  if (!values.ok()) throw std::runtime_error(values.error().message);
  return *values;
}

Animation hundred_keys(const FaceModel& model, Interpolation interpolation) {
  Animation animation;
  animation.interpolation = interpolation;
  for (int k = 0; k < 100; ++k) {
    KeyFrame key;
    key.frame = k * 3.0;
    for (const Parameter& p : model.parameters)
      key.parameters[p.name] = p.min + (p.max - p.min) * (0.5 + 0.5 * std::sin(k * 0.7 + p.max));
    animation.keyframes.push_back(key);
  }
  return animation;
}

}  // namespace mien::bench
