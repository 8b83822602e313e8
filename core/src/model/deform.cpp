#include "mien/model/deform.hpp"

#include <array>
#include <cmath>
#include <cstring>
#include <optional>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>
#include <glm/trigonometric.hpp>

#include "mien/model/parameters.hpp"
#include "mien/model/rig.hpp"

// MIEN_PORTABLE_LOOPS builds the plain loops alone, as on CPUs without these extensions (the
// tests compile deform.cpp that way too, since this machine would always pick AVX-512).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(MIEN_PORTABLE_LOOPS)
#define MIEN_X86_VERSIONS 1
#include "model/xyz_blocks.hpp"
#else
#define MIEN_X86_VERSIONS 0
#endif

namespace mien {
namespace {

// A joint's pose as an affine map x ↦ linear·x + offset.
struct Affine {
  glm::mat3 linear{1.0f};
  glm::vec3 offset{0.0f};

  glm::vec3 apply(const glm::vec3& x) const { return linear * x + offset; }
  Affine then(const Affine& outer) const { return {outer.linear * linear, outer.linear * offset + outer.offset}; }
};

// Each joint's pose relative to its parent (local) and to the model (global).
struct JointPoses {
  std::array<Affine, kMaxJoints> local, global;
};

JointPoses pose_joints(const FaceModel& model, std::span<const double> parameters) {
  JointPoses poses;
  for (size_t j = 0; j < model.joints.size(); ++j) {
    const Joint& joint = model.joints[j];
    const glm::mat3 rotation(glm::mat3_cast(joint_rotation(model, j, parameters)));
    poses.local[j] = {rotation, joint.pivot - rotation * joint.pivot};
    poses.global[j] = joint.parent < 0 ? poses.local[j] : poses.local[j].then(poses.global[size_t(joint.parent)]);
  }
  return poses;
}

// The streaming loops below are plain C++ over floats that GCC vectorises; on x86-64 each is
// also compiled for AVX2 and AVX-512 and the best one for the CPU is chosen when the program
// loads (function multi-versioning), because Debian builds for the baseline x86-64 and these
// loops run 2-4x faster with the wider instructions. The normalising loops have a body of their
// own for AVX-512, in blocks of xyz_blocks.hpp: GCC's vectorised form of them
// stores lane by lane and took 2.8x as long; the blocks do not pay on AVX2, whose compiled
// 16-lane shuffles are slower than the plain loop, nor for the transforms, which GCC vectorises
// well.
#if MIEN_X86_VERSIONS
#define MIEN_VECTOR_CLONES [[gnu::target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")]]
#define MIEN_BASELINE [[gnu::target("default")]]
#define MIEN_AVX2 [[gnu::target("arch=x86-64-v3")]]
#define MIEN_AVX512 [[gnu::target("arch=x86-64-v4")]]
#else
#define MIEN_VECTOR_CLONES
#endif

// An affine map as a row-major 3×4 matrix, the form the loops below read.
struct Rows {
  float m[12];
};

Rows rows_of(const glm::mat3& linear, const glm::vec3& offset) {
  Rows r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.m[4 * i + j] = linear[j][i];
    r.m[4 * i + 3] = offset[i];
  }
  return r;
}

// out[i] = a(in[i]) for `count` xyz triples; `in` may be `out` (each point reads its own slot
// before writing it), but no other overlap.
MIEN_VECTOR_CLONES void transform_points(const Rows& a, const float* in, float* out, size_t count) {
  const float m00 = a.m[0], m01 = a.m[1], m02 = a.m[2], t0 = a.m[3];
  const float m10 = a.m[4], m11 = a.m[5], m12 = a.m[6], t1 = a.m[7];
  const float m20 = a.m[8], m21 = a.m[9], m22 = a.m[10], t2 = a.m[11];
  for (size_t i = 0; i < count; ++i) {
    const float x = in[3 * i], y = in[3 * i + 1], z = in[3 * i + 2];
    out[3 * i] = m00 * x + m01 * y + m02 * z + t0;
    out[3 * i + 1] = m10 * x + m11 * y + m12 * z + t1;
    out[3 * i + 2] = m20 * x + m21 * y + m22 * z + t2;
  }
}

// v[i] += weight[i] × toward(v[i]): a child joint's blend in its parent's frame, with toward = the
// child's local pose minus the identity.
MIEN_VECTOR_CLONES void blend_toward(const Rows& toward, const float* __restrict weight, float* v, size_t count) {
  const float m00 = toward.m[0], m01 = toward.m[1], m02 = toward.m[2], t0 = toward.m[3];
  const float m10 = toward.m[4], m11 = toward.m[5], m12 = toward.m[6], t1 = toward.m[7];
  const float m20 = toward.m[8], m21 = toward.m[9], m22 = toward.m[10], t2 = toward.m[11];
  for (size_t i = 0; i < count; ++i) {
    const float x = v[3 * i], y = v[3 * i + 1], z = v[3 * i + 2];
    v[3 * i] = x + weight[i] * (m00 * x + m01 * y + m02 * z + t0);
    v[3 * i + 1] = y + weight[i] * (m10 * x + m11 * y + m12 * z + t1);
    v[3 * i + 2] = z + weight[i] * (m20 * x + m21 * y + m22 * z + t2);
  }
}

// v[i] = unit(turn(v[i])) for `count` xyz triples (turn's offset unused); (0, 0, 1) for a zero
// vector.
[[gnu::always_inline]] inline void normalize_loop(const Rows& turn, float* v, size_t count) {
  const Rows r = turn;  // a copy: v cannot alias it, so its entries stay in registers
  for (size_t i = 0; i < count; ++i) {
    const float x0 = v[3 * i], y0 = v[3 * i + 1], z0 = v[3 * i + 2];
    const float x = r.m[0] * x0 + r.m[1] * y0 + r.m[2] * z0;
    const float y = r.m[4] * x0 + r.m[5] * y0 + r.m[6] * z0;
    const float z = r.m[8] * x0 + r.m[9] * y0 + r.m[10] * z0;
    const float length_squared = x * x + y * y + z * z;
    const bool nonzero = length_squared > 0.0f;
    const float scale = nonzero ? 1.0f / std::sqrt(length_squared) : 0.0f;
    v[3 * i] = x * scale;
    v[3 * i + 1] = y * scale;
    v[3 * i + 2] = nonzero ? z * scale : 1.0f;
  }
}

#if MIEN_X86_VERSIONS
#pragma GCC diagnostic ignored "-Wpsabi"  // vectors cross no call: see xyz_blocks.hpp
#define MIEN_INLINE_LAMBDA __attribute__((always_inline, target("arch=x86-64-v4")))
MIEN_AVX512 void normalize_points(const Rows& turn, float* v, size_t count) {
  const Rows r = turn;
  xyz::for_each_block(v, v, count,
                      [&](const xyz::Block& p) MIEN_INLINE_LAMBDA { return xyz::normalized(xyz::transform(r.m, p)); });
}
MIEN_AVX2 void normalize_points(const Rows& turn, float* v, size_t count) {
  normalize_loop(turn, v, count);
}
MIEN_BASELINE void normalize_points(const Rows& turn, float* v, size_t count) {
  normalize_loop(turn, v, count);
}
#else
void normalize_points(const Rows& turn, float* v, size_t count) {
  normalize_loop(turn, v, count);
}
#endif

MIEN_VECTOR_CLONES void add_scaled(float weight, const float* __restrict delta, float* __restrict out, size_t count) {
  for (size_t i = 0; i < count; ++i) out[i] += weight * delta[i];
}

// Four floats in one SIMD register (SSE on x86-64, NEON on arm64), with GCC's and Clang's
// vector extensions: glm's vec4 sums compiled to four dependent scalar additions.
typedef float Float4 __attribute__((vector_size(16)));

Float4 load4(const glm::vec3& v) {
  return Float4{v.x, v.y, v.z, 0.0f};
}

// (y, z, x, w): the lane order of a cross product.
Float4 yzx(Float4 v) {
#if defined(__clang__)
  return __builtin_shufflevector(v, v, 1, 2, 0, 3);
#else
  typedef int Int4 __attribute__((vector_size(16)));
  return __builtin_shuffle(v, Int4{1, 2, 0, 3});
#endif
}

// Area-weighted face normals (the cross product's length is twice the area) of the recomputed
// triangles: a × b = (a · b.yzx − a.yzx · b).yzx.
[[gnu::always_inline]] inline void face_normals_loop(const glm::vec3* __restrict positions, size_t vertex_count,
                                                     const uint32_t* __restrict corners, size_t triangles,
                                                     Float4* __restrict out) {
  // One 16-byte load per corner (its w is the next vertex's x, unused), except for the last
  // vertex, which has no next one.
  const uint32_t last = uint32_t(vertex_count - 1);
  auto load = [&](uint32_t v) {
    if (v == last) return load4(positions[v]);
    Float4 f;
    std::memcpy(&f, &positions[v], sizeof f);
    return f;
  };
  for (size_t t = 0; t < triangles; ++t) {
    const Float4 a = load(corners[3 * t]);
    const Float4 e1 = load(corners[3 * t + 1]) - a, e2 = load(corners[3 * t + 2]) - a;
    out[t] = yzx(e1 * yzx(e2) - yzx(e1) * e2);
  }
}

#if MIEN_X86_VERSIONS
// Four triangles at a time, one in each 128-bit lane: the corners' masked loads read x, y and z
// only (so nothing past the last vertex) and the lane shuffles of the cross product stay
// within lanes. Without AVX-512 the four-float loop above is the whole of it (AVX2 adds nothing
// to it), so there is no AVX2 version.
MIEN_AVX512 void face_normals(const glm::vec3* __restrict positions, size_t vertex_count,
                              const uint32_t* __restrict corners, size_t triangles, Float4* __restrict out) {
  const float* xyz = &positions[0].x;
  auto corner = [&](size_t t, int k)
                    MIEN_INLINE_LAMBDA { return _mm_maskz_loadu_ps(0x7, xyz + 3 * size_t(corners[3 * t + k])); };
  auto four = [&](size_t t, int k) MIEN_INLINE_LAMBDA {
    const __m512 v = _mm512_castps128_ps512(corner(t, k));
    return _mm512_insertf32x4(_mm512_insertf32x4(_mm512_insertf32x4(v, corner(t + 1, k), 1), corner(t + 2, k), 2),
                              corner(t + 3, k), 3);
  };
  auto yzx4 = [](__m512 v) MIEN_INLINE_LAMBDA { return _mm512_shuffle_ps(v, v, _MM_SHUFFLE(3, 0, 2, 1)); };
  size_t t = 0;
  for (; t + 4 <= triangles; t += 4) {
    const __m512 a = four(t, 0);
    const __m512 e1 = _mm512_sub_ps(four(t, 1), a), e2 = _mm512_sub_ps(four(t, 2), a);
    _mm512_storeu_ps(&out[t], yzx4(_mm512_fmsub_ps(e1, yzx4(e2), _mm512_mul_ps(yzx4(e1), e2))));
  }
  face_normals_loop(positions, vertex_count, corners + 3 * t, triangles - t, out + t);
}
MIEN_BASELINE void face_normals(const glm::vec3* __restrict positions, size_t vertex_count,
                                const uint32_t* __restrict corners, size_t triangles, Float4* __restrict out) {
  face_normals_loop(positions, vertex_count, corners, triangles, out);
}
#else
void face_normals(const glm::vec3* __restrict positions, size_t vertex_count, const uint32_t* __restrict corners,
                  size_t triangles, Float4* __restrict out) {
  face_normals_loop(positions, vertex_count, corners, triangles, out);
}
#endif

// Each recomputed group's sum of its triangles' face normals (the gather form: every sum is
// written once, with no scattered read-modify-write).
void group_sums(const DeformPlan& plan, const Float4* __restrict faces, float* __restrict sums) {
  const uint32_t* offsets = plan.recomputed_group_offsets.data();
  const uint32_t* triangles = plan.recomputed_group_triangles.data();
  for (size_t g = 0; g < plan.recomputed_groups.size(); ++g) {
    // Two chains of additions, not one: the sum's latency, not its loads, set the pace.
    Float4 even = {0.0f, 0.0f, 0.0f, 0.0f}, odd = even;
    uint32_t k = offsets[g];
    for (; k + 1 < offsets[g + 1]; k += 2) {
      even += faces[triangles[k]];
      odd += faces[triangles[k + 1]];
    }
    if (k < offsets[g + 1]) even += faces[triangles[k]];
    const Float4 sum = even + odd;
    std::memcpy(sums + 3 * g, &sum, 3 * sizeof(float));
  }
}

// Per-thread scratch: it grows once per thread and model size, so the steady state allocates
// nothing.
}  // namespace

struct DeformScratch::Buffers {
  std::vector<float> target_weights;  // per morph target, the sum of its drivers' weights
  std::vector<glm::vec3> blended;     // blended vertices' positions, in blended_vertices order
  std::vector<Float4> faces;          // face normals of the recomputed triangles
  std::vector<float> sums;            // normal sums of the recomputed groups, xyz

  void reserve_for(const FaceModel& m) {
    const DeformPlan& plan = m.plan;
    if (target_weights.size() < m.targets.size()) target_weights.resize(m.targets.size());
    if (blended.size() < plan.blended_vertices.size()) blended.resize(plan.blended_vertices.size());
    if (faces.size() < plan.recomputed_triangles.size()) faces.resize(plan.recomputed_triangles.size());
    if (sums.size() < 3 * plan.recomputed_groups.size()) sums.resize(3 * plan.recomputed_groups.size());
  }
};

DeformScratch::DeformScratch() : buffers_(std::make_unique<Buffers>()) {}
DeformScratch::~DeformScratch() = default;
DeformScratch::DeformScratch(DeformScratch&&) noexcept = default;
DeformScratch& DeformScratch::operator=(DeformScratch&&) noexcept = default;

namespace {

// table += weight × values, over the table's runs of an xyz array.
void add_table(const DenseVertexTable& table, float weight, float* xyz) {
  for (const DenseVertexTable::Run& run : table.runs)
    add_scaled(weight, &table.values[run.offset].x, xyz + 3 * size_t(run.first), 3 * size_t(run.count));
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
  const DeformPlan& plan = m.plan;
  glm::vec3* out = positions.data();
  float* out_xyz = &out[0].x;
  std::optional<DeformScratch> temporary;  // only when the caller gave none
  DeformScratch::Buffers& scratch = (this->scratch ? *this->scratch : temporary.emplace()).buffers();
  scratch.reserve_for(m);

  // Morph targets, over the rest pose.
  float* weights = scratch.target_weights.data();
  target_weights_into(m, parameters, {weights, m.targets.size()});
  std::memcpy(out, m.rest_positions.data(), m.vertex_count() * sizeof(glm::vec3));
  for (size_t i = 0; i < m.targets.size(); ++i)
    if (weights[i] != 0.0f) add_table(plan.morphs[i], weights[i], out_xyz);

  // Joints: body, neck, head, jaw, eyes (parents composed in pose_joints). Vertices that follow
  // joints in a way the plan has no runs for are blended aside first, because the runs pass over
  // them. Then each child joint moves its vertices in its parent's frame, and each joint moves
  // its runs.
  const JointPoses poses = pose_joints(m, parameters);
  const std::array<Affine, kMaxJoints>& joints = poses.global;
  for (size_t k = 0; k < plan.blended_vertices.size(); ++k) {
    const uint32_t v = plan.blended_vertices[k];
    const glm::u8vec4& index = m.joint_indices[v];
    const glm::vec4& weight = m.joint_weights[v];
    glm::vec3 blended(0.0f);
    for (int i = 0; i < kInfluencesPerVertex; ++i)
      if (weight[i] != 0.0f) blended += weight[i] * joints[index[i]].apply(out[v]);
    scratch.blended[k] = blended;
  }
  for (const DeformPlan::ChildBlend& blend : plan.child_blends) {
    const Affine& local = poses.local[blend.joint];
    const Rows toward = rows_of(local.linear - glm::mat3(1.0f), local.offset);
    for (const DenseVertexTable::Run& run : blend.runs)
      blend_toward(toward, blend.weights.data() + run.offset, out_xyz + 3 * size_t(run.first), run.count);
  }
  std::array<Rows, kMaxJoints> moves, turns;  // turns: the linear parts, for normals
  for (size_t j = 0; j < m.joints.size(); ++j) {
    moves[j] = rows_of(joints[j].linear, joints[j].offset);
    turns[j] = rows_of(joints[j].linear, glm::vec3(0.0f));
  }
  for (const VertexRun& run : plan.position_runs)
    transform_points(moves[run.joint], out_xyz + 3 * run.first, out_xyz + 3 * run.first, run.count);
  for (size_t k = 0; k < plan.blended_vertices.size(); ++k) out[plan.blended_vertices[k]] = scratch.blended[k];

  // Normals. The phases write in this order because the runs of each pass over vertices that
  // the later phases then write.
  glm::vec3* out_normals = normals.data();
  float* normal_xyz = &out_normals[0].x;
  // Rigid: the rest normal turned with its joint.
  for (const VertexRun& run : plan.rigid_runs)
    transform_points(turns[run.joint], &m.rest_normals[run.first].x, normal_xyz + 3 * run.first, run.count);
  // Polynomial: constant + first- and second-order terms of the weights, turned, unit length.
  const glm::vec3* constant = plan.polynomial_constant.data();
  for (const VertexRun& run : plan.polynomial_runs) {
    std::memcpy(out_normals + run.first, constant, run.count * sizeof(glm::vec3));
    constant += run.count;
  }
  for (const DeformPlan::NormalTerm& term : plan.normal_terms) {
    const float weight =
        term.other_target < 0 ? weights[term.target] : weights[term.target] * weights[term.other_target];
    if (weight != 0.0f) add_table(term.table, weight, normal_xyz);
  }
  for (const VertexRun& run : plan.polynomial_runs)
    normalize_points(turns[run.joint], normal_xyz + 3 * run.first, run.count);
  // Recomputed from the deformed triangles around them.
  face_normals(out, m.vertex_count(), plan.recomputed_triangle_vertices.data(), plan.recomputed_triangles.size(),
               scratch.faces.data());
  float* sums = scratch.sums.data();
  group_sums(plan, scratch.faces.data(), sums);
  normalize_points(rows_of(glm::mat3(1.0f), glm::vec3(0.0f)), sums, plan.recomputed_groups.size());
  for (size_t g = 0; g < plan.recomputed_groups.size(); ++g)
    out_normals[plan.recomputed_groups[g]] = glm::vec3(sums[3 * g], sums[3 * g + 1], sums[3 * g + 2]);
  for (uint32_t v : plan.normal_copies) out_normals[v] = out_normals[m.normal_group[v]];
  return Status::success();
}

Status deform_into(const FaceModel& model, std::span<const double> parameters, std::span<glm::vec3> positions,
                   std::span<glm::vec3> normals, DeformScratch& scratch) {
  return DeformJob{&model, parameters, positions, normals, &scratch}.run();
}

Status deform_into(const FaceModel& model, std::span<const double> parameters, std::span<glm::vec3> positions,
                   std::span<glm::vec3> normals) {
  return DeformJob{&model, parameters, positions, normals}.run();
}

std::vector<glm::mat4> joint_transforms(const FaceModel& model, std::span<const double> parameters) {
  const JointPoses poses = pose_joints(model, parameters);
  std::vector<glm::mat4> out(model.joints.size());
  for (size_t j = 0; j < out.size(); ++j) {
    out[j] = glm::mat4(poses.global[j].linear);
    out[j][3] = glm::vec4(poses.global[j].offset, 1.0f);
  }
  return out;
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
