// Deformation: parameters → positions and normals of every surface, in the order morphs, jaw,
// eyes, head (DESIGN.md §2). The caller owns the output buffers; the steady state allocates
// nothing, and any number of threads may deform one shared model at once.
#pragma once

#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "mien/error.hpp"
#include "mien/face_model.hpp"

namespace mien {

struct DeformJob {
  // Inputs.
  const FaceModel* model = nullptr;
  std::span<const double> parameters;  // model.parameters.size() values
  // Outputs, model.vertex_count() elements each.
  std::span<glm::vec3> positions;
  std::span<glm::vec3> normals;

  Status validate() const;
  Status run() const;  // validates first; on error the outputs are untouched
};

Status deform_into(const FaceModel& model, std::span<const double> parameters, std::span<glm::vec3> positions,
                   std::span<glm::vec3> normals);

struct DeformedMesh {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;
};
Result<DeformedMesh> deform(const FaceModel& model, std::span<const double> parameters);

// Area-weighted vertex normals, shared across each normal group.
void compute_normals_into(const FaceModel& model, std::span<const glm::vec3> positions, std::span<glm::vec3> normals);

}  // namespace mien
