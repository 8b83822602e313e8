// What deform() precomputes from a model so that each pose does only the work it needs (see
// docs/model.md, "How deformation is computed"):
// - which vertices follow one joint alone, and long runs of them to transform together;
// - each morph target's deltas as dense runs, added with vector instructions;
// - three ways to a vertex normal. Where nothing around a vertex changes shape, the rest
//   normal turned with its joint. Where morphs change the shape but everything around follows one
//   joint, an exact quadratic polynomial of the morph weights (the area-weighted normal sum is
//   bilinear in the positions, which are linear in the weights). Around the jaw blend, where
//   vertices mix joints, recomputed from the deformed triangles.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

namespace mien {

struct FaceModel;

// The joint number of a vertex that blends several joints.
inline constexpr uint8_t kBlendedJoint = 255;

// Consecutive vertices treated alike, with the joint they follow.
struct VertexRun {
  uint32_t first = 0;
  uint32_t count = 0;
  uint8_t joint = 0;
};

// Vectors over runs of consecutive vertices. Gaps of up to kMaxGap vertices inside a run hold
// zero vectors: a few extra zeros cost less than a new run.
struct DenseVertexTable {
  static constexpr uint32_t kMaxGap = 8;
  struct Run {
    uint32_t first = 0;   // first vertex
    uint32_t count = 0;   // vertices
    uint32_t offset = 0;  // into values
  };
  std::vector<Run> runs;
  std::vector<glm::vec3> values;

  // From (vertex, vector) pairs in any order; a vertex listed twice gets their sum.
  static DenseVertexTable from(std::vector<std::pair<uint32_t, glm::dvec3>> entries);
};

struct DeformPlan {
  // Positions. Per morph target, its deltas.
  std::vector<DenseVertexTable> morphs;
  // Positions end in the frame of one joint each (mostly the head), so that one transform per
  // run moves them all. A vertex that follows a joint (the jaw, an eye, the head), wholly or
  // blended with that joint's parent, first moves in the parent's frame: p += w (local(p) − p),
  // where local is the child's pose relative to its parent and w the child's weight. That is the
  // weighted sum of the two global poses, as both end with the parent's. Per such child joint,
  // its weights over runs of vertices (zero in gaps).
  struct ChildBlend {
    uint8_t joint = 0;
    std::vector<DenseVertexTable::Run> runs;
    std::vector<float> weights;
  };
  std::vector<ChildBlend> child_blends;
  // Runs of vertices by the joint whose frame they end in, with the vertices that follow joints in any other way among
  // them: deform blends those aside and writes them last, so the runs stay long.
  std::vector<VertexRun> position_runs;
  std::vector<uint32_t> blended_vertices;

  // Normals, rigid: runs of vertices whose rest normal, turned with their joint, is their normal
  // (nothing around them changes shape), written first (a run may
  // pass over other vertices, which the later phases write).
  std::vector<VertexRun> rigid_runs;

  // Normals, polynomial: for the normal groups whose neighbourhood follows one joint, the
  // area-weighted sum before the joint turns it is
  //   constant + Σ_i w_i first_order_i + Σ_{i≤j} w_i w_j second_order_ij
  // over the morph targets' weights w. polynomial_runs cover those groups (by joint, with other
  // vertices in gaps that later phases overwrite); polynomial_constant is dense along them.
  struct NormalTerm {
    int target = -1;
    int other_target = -1;  // -1: a first-order term
    DenseVertexTable table;
  };
  std::vector<VertexRun> polynomial_runs;
  std::vector<glm::vec3> polynomial_constant;
  std::vector<NormalTerm> normal_terms;
  size_t polynomial_groups = 0;

  // Normals, recomputed: the groups around the jaw blend, the triangles around them (their first
  // index, and their corners' vertices, three per triangle), and for group recomputed_groups[g]
  // its triangles recomputed_group_triangles[recomputed_group_offsets[g] .. [g + 1]] (numbers
  // in recomputed_triangles).
  std::vector<uint32_t> recomputed_groups;
  std::vector<uint32_t> recomputed_triangles;
  std::vector<uint32_t> recomputed_triangle_vertices;
  std::vector<uint32_t> recomputed_group_offsets;
  std::vector<uint32_t> recomputed_group_triangles;

  // Members of polynomial or recomputed groups other than the group's own vertex: they copy it.
  std::vector<uint32_t> normal_copies;

  static DeformPlan derive(const FaceModel& model);
};

}  // namespace mien
