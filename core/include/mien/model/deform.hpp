// Deformation: parameters → positions and normals of every surface, in the order morphs, jaw,
// eyes, head (docs/architecture.md, the face model). The caller owns the output buffers; the steady state allocates
// nothing when the caller also owns the working memory (DeformScratch), and any number of
// threads may deform one shared model at once, each with its own scratch.
#pragma once

#include <memory>
#include <span>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "mien/base/error.hpp"
#include "mien/model/face_model.hpp"

namespace mien {

// Deformation's working memory: summed morph weights, blended vertices, face normals. It is
// sized for a model on first use and reused after that; one per thread of work, never shared.
class DeformScratch {
 public:
  DeformScratch();
  ~DeformScratch();
  DeformScratch(DeformScratch&&) noexcept;
  DeformScratch& operator=(DeformScratch&&) noexcept;

  struct Buffers;  // defined where deformation uses them
  Buffers& buffers() { return *buffers_; }

 private:
  std::unique_ptr<Buffers> buffers_;
};

struct DeformJob {
  // Inputs.
  const FaceModel* model = nullptr;
  std::span<const double> parameters;  // model.parameters.size() values
  // Outputs, model.vertex_count() elements each.
  std::span<glm::vec3> positions;
  std::span<glm::vec3> normals;
  // Working memory; null: a temporary one, allocated for this run.
  DeformScratch* scratch = nullptr;

  Status validate() const;
  Status run() const;  // validates first; on error the outputs are untouched
};

Status deform_into(const FaceModel& model, std::span<const double> parameters, std::span<glm::vec3> positions,
                   std::span<glm::vec3> normals, DeformScratch& scratch);
// The same with a temporary scratch (allocates; for one-off deformations).
Status deform_into(const FaceModel& model, std::span<const double> parameters, std::span<glm::vec3> positions,
                   std::span<glm::vec3> normals);

struct DeformedMesh {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;
};
Result<DeformedMesh> deform(const FaceModel& model, std::span<const double> parameters);

// Each joint's pose in model space for these parameters (what deform() skins with), in the
// model's joint order. The parameters are not validated: one per model parameter.
std::vector<glm::mat4> joint_transforms(const FaceModel& model, std::span<const double> parameters);

// Area-weighted vertex normals, shared across each normal group.
void compute_normals_into(const FaceModel& model, std::span<const glm::vec3> positions, std::span<glm::vec3> normals);

}  // namespace mien
