#include "mien/model/face_model.hpp"

#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <glm/geometric.hpp>

#include "mien/model/deform.hpp"
#include "mien/model/rig.hpp"

namespace mien {

double MorphDriver::weight_at(double value) const {
  return piecewise_linear(keys, value);
}

int FaceModel::find_parameter(std::string_view parameter_name) const {
  for (size_t i = 0; i < parameters.size(); ++i)
    if (parameters[i].name == parameter_name) return int(i);
  return -1;
}

int FaceModel::find_surface(std::string_view surface_name) const {
  for (size_t i = 0; i < surfaces.size(); ++i)
    if (surfaces[i].name == surface_name) return int(i);
  return -1;
}

int FaceModel::find_joint(std::string_view joint_name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == joint_name) return int(i);
  return -1;
}

void FaceModel::finalize() {
  if (normal_group.size() != rest_positions.size()) {
    normal_group.resize(rest_positions.size());
    for (uint32_t i = 0; i < normal_group.size(); ++i) normal_group[i] = i;
  }
  rest_normals.assign(rest_positions.size(), glm::vec3(0.0f));
  compute_normals_into(*this, rest_positions, rest_normals);

  plan = DeformPlan::derive(*this);
  bounds_min = glm::vec3(INFINITY);
  bounds_max = glm::vec3(-INFINITY);
  for (const glm::vec3& p : rest_positions) {
    bounds_min = glm::min(bounds_min, p);
    bounds_max = glm::max(bounds_max, p);
  }

  // The head's family: every joint a parameter turns, and the joints below them.
  std::vector<bool> turned(joints.size(), false), family(joints.size(), false);
  for (const Parameter& p : parameters)
    for (const RotationDriver& r : p.rotations)
      if (r.joint >= 0 && size_t(r.joint) < joints.size()) turned[size_t(r.joint)] = true;
  for (size_t j = 0; j < joints.size(); ++j)  // parents come first
    family[j] = turned[j] || (joints[j].parent >= 0 && family[size_t(joints[j].parent)]);
  framed_vertices.clear();
  const bool skinned = joint_weights.size() == rest_positions.size() && joint_indices.size() == rest_positions.size();
  for (uint32_t v = 0; v < rest_positions.size() && skinned; ++v) {
    float carried = 0.0f;
    for (int i = 0; i < kInfluencesPerVertex; ++i)
      if (joint_indices[v][i] < joints.size() && family[joint_indices[v][i]]) carried += joint_weights[v][i];
    if (carried >= 0.5f) framed_vertices.push_back(v);
  }
  if (framed_vertices.empty())
    for (uint32_t v = 0; v < rest_positions.size(); ++v) framed_vertices.push_back(v);
  framing_min = glm::vec3(INFINITY);
  framing_max = glm::vec3(-INFINITY);
  for (uint32_t v : framed_vertices) {
    framing_min = glm::min(framing_min, rest_positions[v]);
    framing_max = glm::max(framing_max, rest_positions[v]);
  }
}

std::filesystem::path default_face_path() {
  return default_data_dir() / "face.gltf";
}

}  // namespace mien
