#include "mien/model/deform_plan.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include <glm/geometric.hpp>

#include "mien/model/face_model.hpp"

namespace mien {
namespace {

constexpr uint8_t kUnseen = kBlendedJoint - 1;
// A rigid run passes over up to this many other vertices: turning a few normals more costs less
// than starting another run.
constexpr uint32_t kRigidGap = 64;
// Vertices that follow a joint alone get position runs of their own from this many in a row
// (below it, a blend of weight one in their parent's runs costs less than a run).
constexpr uint32_t kOwnRun = 64;

// Per normal group (named by its lowest vertex): the one joint that every vertex of every
// triangle around it has as `joint_of`, or kBlendedJoint when they differ.
std::vector<uint8_t> neighbourhood_joint(const FaceModel& model, const std::vector<uint8_t>& joint_of) {
  std::vector<uint8_t> joint(model.vertex_count(), kUnseen);
  const std::vector<uint32_t>& indices = model.indices;
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    for (size_t a = 0; a < 3; ++a) {
      uint8_t& slot = joint[model.normal_group[indices[t + a]]];
      for (size_t b = 0; b < 3; ++b) {
        const uint8_t j = joint_of[indices[t + b]];
        slot = slot == kUnseen ? j : (slot == j ? slot : kBlendedJoint);
      }
    }
  }
  return joint;
}

// Runs of consecutive `selected` vertices with the same joint. A run may pass over gaps of up to
// `max_gap` vertices that are `fillable` (a later phase writes them again).
std::vector<VertexRun> runs_of(const std::vector<uint32_t>& selected, const std::vector<uint8_t>& joint,
                               uint32_t max_gap, const std::vector<bool>& fillable) {
  std::vector<VertexRun> runs;
  for (uint32_t v : selected) {
    VertexRun* run = runs.empty() ? nullptr : &runs.back();
    bool extends = run != nullptr && run->joint == joint[v] && v <= run->first + run->count + max_gap;
    for (uint32_t gap = extends ? run->first + run->count : v; gap < v && extends; ++gap) extends = fillable[gap];
    if (extends) {
      run->count = v - run->first + 1;
    } else {
      runs.push_back({v, 1, joint[v]});
    }
  }
  return runs;
}

// The polynomial normal sums of `groups` (each with one joint around it): the constant, first-
// and second-order coefficients of every triangle around them, in double precision, summed per
// group. A triangle's corners are rest + Σ w_i delta_i, so with edges e1 = E1 + Σ w_i e1_i and
// e2 = E2 + Σ w_i e2_i its area vector e1 × e2 is
//   E1×E2 + Σ_i w_i (E1×e2_i + e1_i×E2) + Σ_i w_i² e1_i×e2_i + Σ_{i<j} w_i w_j (e1_i×e2_j + e1_j×e2_i).
void derive_polynomial_normals(const FaceModel& model, const std::vector<uint32_t>& groups,
                               const std::vector<uint8_t>& single_joint, const std::vector<bool>& fillable,
                               DeformPlan& plan) {
  const size_t n = model.vertex_count();
  const size_t target_count = model.targets.size();
  std::vector<std::vector<std::pair<int, glm::dvec3>>> deltas_at(n);
  for (size_t i = 0; i < target_count; ++i) {
    const MorphTarget& target = model.targets[i];
    for (size_t k = 0; k < target.vertices.size(); ++k) {
      auto& at = deltas_at[target.vertices[k]];
      auto found = std::find_if(at.begin(), at.end(), [&](const auto& d) { return d.first == int(i); });
      if (found == at.end())
        at.emplace_back(int(i), glm::dvec3(target.deltas[k]));
      else
        found->second += glm::dvec3(target.deltas[k]);
    }
  }
  std::vector<bool> polynomial(n, false);
  for (uint32_t g : groups) polynomial[g] = true;

  std::vector<glm::dvec3> constant(n, glm::dvec3(0.0));
  // Terms by (target, other target): other = target_count stands for "first order".
  std::vector<std::vector<std::pair<uint32_t, glm::dvec3>>> terms(target_count * (target_count + 1));
  auto term = [&](size_t i, size_t j) -> auto& {
    return terms[i * (target_count + 1) + j];
  };
  const std::vector<uint32_t>& indices = model.indices;
  std::vector<int> touching;
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const uint32_t a = indices[t], b = indices[t + 1], c = indices[t + 2];
    const uint32_t corner_groups[3] = {model.normal_group[a], model.normal_group[b], model.normal_group[c]};
    if (!polynomial[corner_groups[0]] && !polynomial[corner_groups[1]] && !polynomial[corner_groups[2]]) continue;
    const glm::dvec3 ra(model.rest_positions[a]), rb(model.rest_positions[b]), rc(model.rest_positions[c]);
    const glm::dvec3 E1 = rb - ra, E2 = rc - ra;
    touching.clear();
    for (uint32_t v : {a, b, c})
      for (const auto& [target, delta] : deltas_at[v])
        if (std::find(touching.begin(), touching.end(), target) == touching.end()) touching.push_back(target);
    std::sort(touching.begin(), touching.end());
    auto delta = [&](uint32_t v, int target) {
      for (const auto& [i, d] : deltas_at[v])
        if (i == target) return d;
      return glm::dvec3(0.0);
    };
    std::vector<glm::dvec3> e1(touching.size()), e2(touching.size());
    for (size_t k = 0; k < touching.size(); ++k) {
      e1[k] = delta(b, touching[k]) - delta(a, touching[k]);
      e2[k] = delta(c, touching[k]) - delta(a, touching[k]);
    }
    for (const uint32_t g : corner_groups) {
      if (!polynomial[g]) continue;
      constant[g] += glm::cross(E1, E2);
      for (size_t k = 0; k < touching.size(); ++k) {
        const auto i = size_t(touching[k]);
        term(i, target_count).emplace_back(g, glm::cross(E1, e2[k]) + glm::cross(e1[k], E2));
        term(i, i).emplace_back(g, glm::cross(e1[k], e2[k]));
        for (size_t l = k + 1; l < touching.size(); ++l)
          term(i, size_t(touching[l])).emplace_back(g, glm::cross(e1[k], e2[l]) + glm::cross(e1[l], e2[k]));
      }
    }
  }

  plan.polynomial_groups = groups.size();
  plan.polynomial_runs = runs_of(groups, single_joint, DenseVertexTable::kMaxGap, fillable);
  plan.polynomial_constant.clear();
  for (const VertexRun& run : plan.polynomial_runs)
    for (uint32_t v = run.first; v < run.first + run.count; ++v)
      plan.polynomial_constant.push_back(polynomial[v] ? glm::vec3(constant[v]) : glm::vec3(0.0f));
  plan.normal_terms.clear();
  for (size_t i = 0; i < target_count; ++i) {
    for (size_t j = i; j <= target_count; ++j) {
      if (term(i, j).empty()) continue;
      plan.normal_terms.push_back({int(i), j == target_count ? -1 : int(j), DenseVertexTable::from(term(i, j))});
    }
  }
}

// A vertex's (child joint, its weight) when the vertex follows a joint that has a parent alone
// (weight one) or blended with that parent, with weights that add up to one. The vertex then
// moves in the parent's frame, whatever the parent's own place in the hierarchy.
std::optional<std::pair<size_t, float>> child_blend_of(const FaceModel& model, uint32_t v) {
  int joints[2];
  float weights[2];
  int found = 0;
  for (int k = 0; k < kInfluencesPerVertex; ++k) {
    if (model.joint_weights[v][k] == 0.0f) continue;
    if (found == 2) return std::nullopt;
    joints[found] = model.joint_indices[v][k];
    weights[found++] = model.joint_weights[v][k];
  }
  auto parent = [&](int joint) { return model.joints[size_t(joint)].parent; };
  auto has_parent = [&](int joint) { return parent(joint) >= 0; };
  if (found == 0 || std::abs((found == 2 ? weights[0] + weights[1] : weights[0]) - 1.0f) > 1e-6f) return std::nullopt;
  if (found == 1) return has_parent(joints[0]) ? std::optional{std::pair{size_t(joints[0]), 1.0f}} : std::nullopt;
  for (int child = 0; child < 2; ++child)
    if (has_parent(joints[child]) && parent(joints[child]) == joints[1 - child])
      return std::pair{size_t(joints[child]), weights[child]};
  return std::nullopt;
}

// Puts `value` at `vertex` in runs of consecutive vertices over `values`, vertices in increasing
// order: a gap of up to kMaxGap vertices stays inside a run as zeros, and the same vertex again
// adds to its value.
template <class T>
void place_in_runs(std::vector<DenseVertexTable::Run>& runs, std::vector<T>& values, uint32_t vertex, const T& value) {
  DenseVertexTable::Run* run = runs.empty() ? nullptr : &runs.back();
  if (run != nullptr && run->first + run->count == vertex + 1) {
    values.back() += value;
    return;
  }
  if (run == nullptr || vertex > run->first + run->count + DenseVertexTable::kMaxGap) {
    runs.push_back({vertex, 0, uint32_t(values.size())});
    run = &runs.back();
  }
  for (; run->first + run->count <= vertex; ++run->count) values.push_back(T(0));
  values.back() = value;
}

DeformPlan::ChildBlend child_blend_table(uint8_t joint, const std::vector<std::pair<uint32_t, float>>& weights) {
  DeformPlan::ChildBlend blend;
  blend.joint = joint;
  for (const auto& [vertex, weight] : weights) place_in_runs(blend.runs, blend.weights, vertex, weight);
  return blend;
}

}  // namespace

DenseVertexTable DenseVertexTable::from(std::vector<std::pair<uint32_t, glm::dvec3>> entries) {
  std::stable_sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  DenseVertexTable table;
  std::vector<glm::dvec3> sums;
  for (const auto& [vertex, value] : entries) place_in_runs(table.runs, sums, vertex, value);
  table.values.assign(sums.begin(), sums.end());
  return table;
}

DeformPlan DeformPlan::derive(const FaceModel& model) {
  DeformPlan plan;
  const size_t n = model.vertex_count();
  // Per vertex: the joint it follows alone, or kBlendedJoint.
  std::vector<uint8_t> single_joint(n, kBlendedJoint);
  for (size_t v = 0; v < n && v < model.joint_weights.size(); ++v)
    if (model.joint_weights[v].x == 1.0f) single_joint[v] = model.joint_indices[v].x;

  // Positions.
  for (const MorphTarget& target : model.targets) {
    std::vector<std::pair<uint32_t, glm::dvec3>> entries;
    for (size_t k = 0; k < target.vertices.size(); ++k) entries.emplace_back(target.vertices[k], target.deltas[k]);
    plan.morphs.push_back(DenseVertexTable::from(std::move(entries)));
  }
  // Positions end in the frame of one joint: a vertex that follows a joint wholly or blended with
  // the joint's parent is first moved in the parent's frame (child_blends); one that follows
  // joints in some other way is blended aside (blended_vertices). Long stretches of vertices
  // that follow one joint alone (the head, an eye, the lower teeth) keep runs of their own
  // instead, which move them in one step instead of two.
  std::vector<uint8_t> frame_joint(n, kBlendedJoint);
  std::vector<bool> own_run(n, false);
  for (uint32_t first = 0, end; first < n; first = end) {
    for (end = first + 1; end < n && single_joint[end] == single_joint[first];) ++end;
    if (single_joint[first] != kBlendedJoint && end - first >= kOwnRun)
      std::fill(own_run.begin() + first, own_run.begin() + end, true);
  }
  std::vector<std::vector<std::pair<uint32_t, float>>> child_weights(model.joints.size());
  for (uint32_t v = 0; v < n; ++v) {
    const uint8_t joint = single_joint[v];
    if (joint != kBlendedJoint && (model.joints[joint].parent < 0 || own_run[v])) {
      frame_joint[v] = joint;
    } else if (const auto blend = child_blend_of(model, v)) {
      frame_joint[v] = uint8_t(model.joints[blend->first].parent);
      child_weights[blend->first].emplace_back(v, blend->second);
    } else {
      plan.blended_vertices.push_back(v);
    }
  }
  for (size_t j = 0; j < model.joints.size(); ++j)
    if (!child_weights[j].empty()) plan.child_blends.push_back(child_blend_table(uint8_t(j), child_weights[j]));
  for (uint32_t v = 0; v < n; ++v) {
    const uint8_t joint = frame_joint[v];
    VertexRun* run = plan.position_runs.empty() ? nullptr : &plan.position_runs.back();
    if (run != nullptr && (joint == kBlendedJoint || joint == run->joint)) {
      ++run->count;
    } else {
      plan.position_runs.push_back({v, 1, joint == kBlendedJoint ? uint8_t(0) : joint});
    }
  }

  // Normals. A group is rigid when every vertex around it follows one joint and no morph moves
  // any of them; polynomial when they follow one joint and morphs move some; else recomputed.
  std::vector<uint8_t> moving_joint = single_joint;
  for (const MorphTarget& target : model.targets)
    for (uint32_t v : target.vertices) moving_joint[v] = kBlendedJoint;
  const std::vector<uint8_t> rigid_joint = neighbourhood_joint(model, moving_joint);
  const std::vector<uint8_t> group_joint = neighbourhood_joint(model, single_joint);
  // Per vertex: the joint that turns its rest normal when nothing around it changes shape.
  std::vector<uint8_t> rigid_normal_joint(n, kBlendedJoint);
  std::vector<uint32_t> rigid, polynomial;
  std::vector<bool> recomputed(n, false);
  for (uint32_t v = 0; v < n; ++v) {
    const uint32_t g = model.normal_group[v];
    const uint8_t joint = rigid_joint[g];
    if (joint != kBlendedJoint && joint != kUnseen) {
      rigid_normal_joint[v] = joint;
      rigid.push_back(v);
      continue;
    }
    if (g != v) {
      plan.normal_copies.push_back(v);
    } else if (group_joint[v] != kBlendedJoint && group_joint[v] != kUnseen) {
      polynomial.push_back(v);
    } else {
      plan.recomputed_groups.push_back(v);
      recomputed[v] = true;
    }
  }
  // Rigid normals are written first, so their runs may pass over any other vertex; polynomial
  // runs, written next, only over those that the recomputation and the copies write last.
  std::vector<bool> not_rigid(n);
  for (uint32_t v = 0; v < n; ++v) not_rigid[v] = rigid_normal_joint[v] == kBlendedJoint;
  plan.rigid_runs = runs_of(rigid, rigid_normal_joint, kRigidGap, not_rigid);
  std::vector<bool> written_last(n, false);
  for (uint32_t v : plan.normal_copies) written_last[v] = true;
  for (uint32_t v : plan.recomputed_groups) written_last[v] = true;
  derive_polynomial_normals(model, polynomial, single_joint, written_last, plan);

  const std::vector<uint32_t>& indices = model.indices;
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    bool around = false;
    for (size_t k = 0; k < 3; ++k) around |= recomputed[model.normal_group[indices[t + k]]];
    if (!around) continue;
    plan.recomputed_triangles.push_back(uint32_t(t));
    for (size_t k = 0; k < 3; ++k) plan.recomputed_triangle_vertices.push_back(indices[t + k]);
  }
  // Each recomputed group's triangles, as a compressed sparse row table (deform sums them in
  // gather form). Groups with the same number of triangles come together, so the length of the
  // summing loop changes rarely and its branch is predicted (in vertex order it mispredicted
  // about once per group, which cost more than the sums).
  std::vector<uint32_t> valence(n, 0);
  for (uint32_t v : plan.recomputed_triangle_vertices) ++valence[model.normal_group[v]];
  std::stable_sort(plan.recomputed_groups.begin(), plan.recomputed_groups.end(),
                   [&](uint32_t a, uint32_t b) { return valence[a] < valence[b]; });
  std::vector<uint32_t> slot(n, UINT32_MAX);
  for (size_t g = 0; g < plan.recomputed_groups.size(); ++g) slot[plan.recomputed_groups[g]] = uint32_t(g);
  std::vector<uint32_t>& offsets = plan.recomputed_group_offsets;
  offsets.assign(plan.recomputed_groups.size() + 1, 0);
  for (uint32_t v : plan.recomputed_triangle_vertices)
    if (const uint32_t g = slot[model.normal_group[v]]; g != UINT32_MAX) ++offsets[g + 1];
  for (size_t g = 0; g < plan.recomputed_groups.size(); ++g) offsets[g + 1] += offsets[g];
  plan.recomputed_group_triangles.assign(offsets.back(), 0);
  std::vector<uint32_t> next(offsets.begin(), offsets.end() - 1);
  for (size_t k = 0; k < plan.recomputed_triangle_vertices.size(); ++k)
    if (const uint32_t g = slot[model.normal_group[plan.recomputed_triangle_vertices[k]]]; g != UINT32_MAX)
      plan.recomputed_group_triangles[next[g]++] = uint32_t(k / 3);
  return plan;
}

}  // namespace mien
