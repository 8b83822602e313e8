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

  derive_framings();
}

std::vector<bool> FaceModel::turned_joints() const {
  std::vector<bool> turned(joints.size(), false);
  for (const Parameter& p : parameters)
    for (const RotationDriver& r : p.rotations)
      if (r.joint >= 0 && size_t(r.joint) < joints.size()) turned[size_t(r.joint)] = true;
  return turned;
}

bool FaceModel::joint_below(size_t j, size_t ancestor) const {
  for (int up = joints[j].parent; up >= 0; up = joints[size_t(up)].parent)
    if (size_t(up) == ancestor) return true;
  return false;
}

std::vector<size_t> FaceModel::head_turning_parameters() const {
  const std::vector<bool> turned = turned_joints();
  auto outermost = [&](size_t joint) {
    for (int up = joints[joint].parent; up >= 0; up = joints[size_t(up)].parent)
      if (turned[size_t(up)]) return false;
    return true;
  };
  std::vector<size_t> turning;
  for (size_t p = 0; p < parameters.size(); ++p)
    for (const RotationDriver& r : parameters[p].rotations)
      if (r.joint >= 0 && size_t(r.joint) < joints.size() && outermost(size_t(r.joint)) &&
          std::find(turning.begin(), turning.end(), p) == turning.end())
        turning.push_back(p);
  return turning;
}

void FaceModel::derive_framings() {
  // Joints a parameter turns; parents come before their children.
  const std::vector<bool> turned = turned_joints();
  // The bust's root is the outermost turning joint; the head is the innermost turning joint that
  // carries another turning joint (the jaw, an eye), or the bust's root when none does.
  std::vector<bool> bust_family(joints.size(), false), head_family(joints.size(), false),
      inner_family(joints.size(), false);
  int head = -1;
  for (size_t j = 0; j < joints.size(); ++j) {
    bust_family[j] = turned[j] || (joints[j].parent >= 0 && bust_family[size_t(joints[j].parent)]);
    if (!turned[j]) continue;
    for (size_t k = 0; k < joints.size(); ++k)
      if (turned[k] && joint_below(k, j) && (head < 0 || joint_below(j, size_t(head)))) head = int(j);
  }
  if (head < 0)
    for (size_t j = 0; j < joints.size() && head < 0; ++j)
      if (turned[j]) head = int(j);
  for (size_t j = 0; j < joints.size(); ++j) {
    head_family[j] = head >= 0 && (int(j) == head || joint_below(j, size_t(head)));
    inner_family[j] = head >= 0 && int(j) != head && head_family[j] && turned[j];
    if (joints[j].parent >= 0 && inner_family[size_t(joints[j].parent)]) inner_family[j] = true;
  }
  const bool skinned = joint_weights.size() == rest_positions.size() && joint_indices.size() == rest_positions.size();
  auto carried = [&](uint32_t v, const std::vector<bool>& family) {
    float weight = 0.0f;
    for (int i = 0; i < kInfluencesPerVertex; ++i)
      if (joint_indices[v][i] < joints.size() && family[joint_indices[v][i]]) weight += joint_weights[v][i];
    return weight;
  };
  // A vertex an expression moves markedly: a morph target moves it by at least a fifth of the
  // target's largest move (so a brow raise's fade up the forehead does not count), or a joint
  // below the head carries it nearly whole (the chin, not the skin under it, where the jaw's
  // pull fades into the neck).
  constexpr float kMarkedMove = 0.5f, kCarriedWhole = 0.95f;
  std::vector<bool> moved(rest_positions.size(), false);
  for (const MorphTarget& t : targets) {
    float largest = 0.0f;
    for (const glm::vec3& d : t.deltas) largest = std::max(largest, glm::length(d));
    for (size_t i = 0; i < t.vertices.size() && i < t.deltas.size(); ++i)
      if (t.vertices[i] < moved.size() && largest > 0.0f && glm::length(t.deltas[i]) >= kMarkedMove * largest)
        moved[t.vertices[i]] = true;
  }
  FramedRegion& bust = framings[size_t(Framing::bust)];
  FramedRegion& head_region = framings[size_t(Framing::head)];
  FramedRegion& face = framings[size_t(Framing::face)];
  for (FramedRegion* r : {&bust, &head_region, &face}) r->vertices.clear();
  for (uint32_t v = 0; v < rest_positions.size() && skinned; ++v) {
    if (carried(v, bust_family) < 0.5f) continue;
    bust.vertices.push_back(v);
    if (carried(v, head_family) < 0.5f) continue;
    head_region.vertices.push_back(v);
    if (moved[v] || carried(v, inner_family) >= kCarriedWhole) face.vertices.push_back(v);
  }
  // Without a rig to tell them apart, each framing falls back to the next wider one.
  if (bust.vertices.empty())
    for (uint32_t v = 0; v < rest_positions.size(); ++v) bust.vertices.push_back(v);
  if (head_region.vertices.empty()) head_region.vertices = bust.vertices;
  if (face.vertices.empty()) face.vertices = head_region.vertices;
  for (FramedRegion* r : {&bust, &head_region, &face}) {
    r->min = glm::vec3(INFINITY);
    r->max = glm::vec3(-INFINITY);
    for (uint32_t v : r->vertices) {
      r->min = glm::min(r->min, rest_positions[v]);
      r->max = glm::max(r->max, rest_positions[v]);
    }
  }
}

std::filesystem::path default_face_path() {
  return default_data_dir() / "face.gltf";
}

}  // namespace mien
