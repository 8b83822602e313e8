#include "mien/deform.hpp"

#include <array>
#include <cstring>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>
#include <glm/trigonometric.hpp>

#include "mien/parameters.hpp"

namespace mien {
namespace {

// A joint's pose as an affine map x ↦ linear·x + offset.
struct Affine {
  glm::mat3 linear{1.0f};
  glm::vec3 offset{0.0f};

  glm::vec3 apply(const glm::vec3& x) const { return linear * x + offset; }
  Affine then(const Affine& outer) const { return {outer.linear * linear, outer.linear * offset + outer.offset}; }
};

std::array<Affine, kMaxJoints> pose_joints(const FaceModel& model, std::span<const double> parameters) {
  std::array<glm::mat3, kMaxJoints> rotation;
  rotation.fill(glm::mat3(1.0f));
  for (size_t p = 0; p < model.parameters.size(); ++p) {
    for (const RotationDriver& driver : model.parameters[p].rotations) {
      const float radians = glm::radians(float(parameters[p] * driver.degrees_per_unit));
      if (radians == 0.0f) continue;
      rotation[size_t(driver.joint)] =
          rotation[size_t(driver.joint)] * glm::mat3(glm::rotate(glm::mat4(1.0f), radians, driver.axis));
    }
  }
  std::array<Affine, kMaxJoints> global;
  for (size_t j = 0; j < model.joints.size(); ++j) {
    const Joint& joint = model.joints[j];
    const Affine local{rotation[j], joint.pivot - rotation[j] * joint.pivot};
    global[j] = joint.parent < 0 ? local : local.then(global[size_t(joint.parent)]);
  }
  return global;
}

}  // namespace

Status DeformJob::validate() const {
  if (model == nullptr) return Error{"deform: no model"};
  if (positions.size() != model->vertex_count() || normals.size() != model->vertex_count())
    return Error{"deform: output buffers need " + std::to_string(model->vertex_count()) + " elements, got " +
                 std::to_string(positions.size()) + " positions and " + std::to_string(normals.size()) + " normals"};
  return validate_parameters(*model, parameters);
}

Status DeformJob::run() const {
  if (Status status = validate(); !status.ok()) return status;
  const FaceModel& m = *model;
  const glm::vec3* rest = m.rest_positions.data();
  glm::vec3* out = positions.data();
  glm::vec3* out_normals = normals.data();
  for (const FaceModel::VertexRun& run : m.moving_runs)
    std::memcpy(out + run.first, rest + run.first, run.count * sizeof(glm::vec3));

  // Morph targets touch moving vertices only (finalize() makes every morphed vertex moving).
  for (size_t p = 0; p < m.parameters.size(); ++p) {
    for (const MorphDriver& driver : m.parameters[p].morphs) {
      const float weight = float(driver.weight_at(parameters[p]));
      if (weight == 0.0f) continue;
      const MorphTarget& target = m.targets[size_t(driver.target)];
      for (size_t k = 0; k < target.vertices.size(); ++k) out[target.vertices[k]] += weight * target.deltas[k];
    }
  }

  const std::array<Affine, kMaxJoints> joints = pose_joints(m, parameters);
  for (const FaceModel::VertexRun& run : m.moving_runs) {
    const uint32_t end = run.first + run.count;
    if (run.joint != FaceModel::kBlended) {
      const Affine a = joints[run.joint];
      for (uint32_t v = run.first; v < end; ++v) out[v] = a.apply(out[v]);
      continue;
    }
    for (uint32_t v = run.first; v < end; ++v) {
      const glm::u8vec4& index = m.joint_indices[v];
      const glm::vec4& weight = m.joint_weights[v];
      const glm::vec3 moved = out[v];
      glm::vec3 blended(0.0f);
      for (int k = 0; k < kInfluencesPerVertex; ++k)
        if (weight[k] != 0.0f) blended += weight[k] * joints[index[k]].apply(moved);
      out[v] = blended;
    }
  }

  // Rigid parts: one transform of the rest pose (their normals follow below).
  for (const FaceModel::VertexRun& run : m.rigid_runs) {
    const Affine a = joints[run.joint];
    const uint32_t end = run.first + run.count;
    for (uint32_t v = run.first; v < end; ++v) out[v] = a.apply(rest[v]);
  }

  // Elsewhere the surface changed shape: area-weighted normals, recomputed.
  const uint32_t* group = m.normal_group.data();
  for (uint32_t g : m.dynamic_groups) out_normals[g] = glm::vec3(0.0f);
  const glm::u32vec2* corner = m.dynamic_corners.data();
  for (size_t t = 0; t < m.dynamic_triangles.size(); ++t, corner += 3) {
    const glm::vec3 a = out[corner[0].x];
    const glm::vec3 n = glm::cross(out[corner[1].x] - a, out[corner[2].x] - a);
    out_normals[corner[0].y] += n;
    out_normals[corner[1].y] += n;
    out_normals[corner[2].y] += n;
  }
  // A dynamic triangle may touch a rigid vertex and add to its slot: rigid normals are written
  // after the scatter, as the rest normal turned (exact for a rigid neighbourhood).
  const glm::vec3* rest_normals = m.rest_normals.data();
  for (const FaceModel::VertexRun& run : m.rigid_runs) {
    const glm::mat3 r = joints[run.joint].linear;
    const uint32_t end = run.first + run.count;
    for (uint32_t v = run.first; v < end; ++v) out_normals[v] = r * rest_normals[v];
  }
  for (uint32_t g : m.dynamic_groups) {
    const float length = glm::length(out_normals[g]);
    out_normals[g] = length > 0.0f ? out_normals[g] / length : glm::vec3(0.0f, 0.0f, 1.0f);
  }
  for (uint32_t v : m.dynamic_copies) out_normals[v] = out_normals[group[v]];
  return Status::success();
}

Status deform_into(const FaceModel& model, std::span<const double> parameters, std::span<glm::vec3> positions,
                   std::span<glm::vec3> normals) {
  return DeformJob{&model, parameters, positions, normals}.run();
}

Result<DeformedMesh> deform(const FaceModel& model, std::span<const double> parameters) {
  DeformedMesh mesh;
  mesh.positions.resize(model.vertex_count());
  mesh.normals.resize(model.vertex_count());
  if (Status status = deform_into(model, parameters, mesh.positions, mesh.normals); !status.ok()) return status.error();
  return mesh;
}

void compute_normals_into(const FaceModel& model, std::span<const glm::vec3> positions, std::span<glm::vec3> normals) {
  const uint32_t* group = model.normal_group.data();
  std::memset(static_cast<void*>(normals.data()), 0, normals.size() * sizeof(glm::vec3));
  const std::vector<uint32_t>& indices = model.indices;
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const uint32_t a = indices[t], b = indices[t + 1], c = indices[t + 2];
    // The cross product's length is twice the triangle's area: area weighting for free.
    const glm::vec3 n = glm::cross(positions[b] - positions[a], positions[c] - positions[a]);
    normals[group[a]] += n;
    normals[group[b]] += n;
    normals[group[c]] += n;
  }
  for (size_t v = 0; v < normals.size(); ++v) {
    if (group[v] == v) {
      const float length = glm::length(normals[v]);
      normals[v] = length > 0.0f ? normals[v] / length : glm::vec3(0.0f, 0.0f, 1.0f);
    } else {
      normals[v] = normals[group[v]];  // groups are named by their lowest vertex: already done
    }
  }
}

}  // namespace mien
