#include <atomic>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <thread>

#define GLM_ENABLE_EXPERIMENTAL
#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtx/string_cast.hpp>

#include "mien/model/deform.hpp"
#include "mien/model/parameters.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using glm::vec3;
using test::model;  // (test_support.hpp)

DeformedMesh deformed(const NamedValues& values) {
  auto mesh = deform(model(), test::with(model(), values));
  EXPECT_TRUE(mesh.ok());
  return std::move(mesh).value();
}

// Largest displacement of the given vertices from rest.
float max_motion(const DeformedMesh& mesh, const std::vector<uint32_t>& vertices) {
  float m = 0;
  for (uint32_t v : vertices) m = std::max(m, glm::distance(mesh.positions[v], model().rest_positions[v]));
  return m;
}

std::vector<uint32_t> vertices_of(std::initializer_list<const char*> surfaces) {
  std::vector<uint32_t> all;
  for (const char* s : surfaces) {
    const auto ids = test::surface_vertices(model(), s);
    all.insert(all.end(), ids.begin(), ids.end());
  }
  return all;
}

// Motions below this are numerical noise (cm): float rounding of sparse deltas.
constexpr float kStill = 1e-5f;

TEST(Deform, DefaultParametersGiveTheRestPose) {
  const DeformedMesh mesh = deformed({});
  for (size_t v = 0; v < model().vertex_count(); ++v) {
    ASSERT_NEAR(glm::distance(mesh.positions[v], model().rest_positions[v]), 0.0f, kStill) << v;
    ASSERT_NEAR(glm::distance(mesh.normals[v], model().rest_normals[v]), 0.0f, 1e-5f) << v;
  }
}

TEST(Deform, EachParameterMovesOnlyItsOwnRegion) {
  const auto mouth = vertices_of({"lips", "upper_teeth", "lower_teeth", "tongue", "mouth_cavity"});
  const auto eyes = vertices_of({"sclera", "irises", "pupils"});
  const auto lids = vertices_of({"eyelids"});
  const auto brows = vertices_of({"eyebrows"});
  const auto hair = vertices_of({"hair"});
  std::vector<uint32_t> forehead;
  for (uint32_t v : test::surface_vertices(model(), "skin"))
    if (model().rest_positions[v].y > 4.0f) forehead.push_back(v);

  EXPECT_LT(max_motion(deformed({{"eyelid", 0}}), mouth), kStill) << "eyelid moved the mouth";
  EXPECT_LT(max_motion(deformed({{"eyelid", 0}}), brows), kStill) << "eyelid moved the brows";
  EXPECT_GT(max_motion(deformed({{"eyelid", 0}}), lids), 0.5f) << "eyelid did not move the lids";
  EXPECT_LT(max_motion(deformed({{"jawangle", 25}}), forehead), kStill) << "jaw moved the forehead";
  EXPECT_LT(max_motion(deformed({{"jawangle", 25}}), eyes), kStill) << "jaw moved the eyes";
  EXPECT_GT(max_motion(deformed({{"jawangle", 25}}), vertices_of({"lower_teeth"})), 1.0f);
  EXPECT_LT(max_motion(deformed({{"jawangle", 25}}), vertices_of({"upper_teeth"})), kStill);
  for (const char* p : {"eyebrow", "browinner"}) {
    for (double value : {-1.0, 1.0}) {
      const DeformedMesh mesh = deformed({{p, value}});
      EXPECT_LT(max_motion(mesh, mouth), kStill) << p << " moved the mouth";
      EXPECT_LT(max_motion(mesh, eyes), kStill) << p << " moved the eyes";
      EXPECT_GT(max_motion(mesh, brows), 0.2f) << p << " did not move the brows";
    }
  }
  for (const char* p : {"smile", "lipwidth"}) {
    for (double value : {-1.0, 1.0}) {
      const DeformedMesh mesh = deformed({{p, value}});
      EXPECT_LT(max_motion(mesh, eyes), kStill) << p << " moved the eyes";
      EXPECT_LT(max_motion(mesh, lids), kStill) << p << " moved the lids";
      EXPECT_LT(max_motion(mesh, brows), kStill) << p << " moved the brows";
      EXPECT_LT(max_motion(mesh, forehead), kStill) << p << " moved the forehead";
      EXPECT_GT(max_motion(mesh, vertices_of({"lips"})), 0.3f) << p << " did not move the lips";
    }
  }
  for (const char* p : {"gazeheight", "gazewidth"}) {
    const DeformedMesh mesh = deformed({{p, 1.0}});
    EXPECT_GT(max_motion(mesh, vertices_of({"irises"})), 0.3f);
    EXPECT_LT(max_motion(mesh, vertices_of({"skin", "lips", "eyelids", "eyebrows"})), kStill) << p;
  }
  const DeformedMesh pupil = deformed({{"pupil", 1.0}});
  EXPECT_GT(max_motion(pupil, vertices_of({"pupils"})), 0.05f);
  EXPECT_LT(max_motion(pupil, vertices_of({"skin", "sclera", "eyelids"})), kStill);
  const DeformedMesh turned = deformed({{"yangle", 30}});
  EXPECT_GT(max_motion(turned, hair), 3.0f) << "the head turn left the back of the head behind";
}

TEST(Deform, TheJawAtItsMaximumOpensAClearGapBetweenTheInnerLips) {
  // At rest the inner lips meet: pairs of lip vertices in one place on the midline.
  const auto lips = test::surface_vertices(model(), "lips");
  std::vector<std::pair<uint32_t, uint32_t>> meeting;
  for (uint32_t a : lips)
    for (uint32_t b : lips)
      if (a < b && std::abs(model().rest_positions[a].x) < 0.3f &&
          glm::distance(model().rest_positions[a], model().rest_positions[b]) < 1e-4f)
        meeting.emplace_back(a, b);
  ASSERT_GE(meeting.size(), 1u) << "the rest pose's lips do not meet";
  const DeformedMesh open = deformed({{"jawangle", 25}});
  for (auto [a, b] : meeting) EXPECT_GT(glm::distance(open.positions[a], open.positions[b]), 1.5f);
}

// Rays from in front of the face through the eye opening: which surface do they meet first?
std::map<std::string, int> eye_hits(const DeformedMesh& mesh) {
  std::map<std::string, int> hits;
  for (const char* eye : {"eye_r", "eye_l"}) {
    const vec3 c = model().joints[size_t(model().find_joint(eye))].pivot;
    for (float dx = -1.4f; dx <= 1.4f; dx += 0.1f)
      for (float dy = -0.8f; dy <= 0.8f; dy += 0.05f)
        ++hits[test::first_hit_surface(model(), mesh.positions, c + vec3(dx, dy, 30.0f), vec3(0, 0, -1))];
  }
  return hits;
}

TEST(Deform, ClosedEyelidsCoverTheEyesCompletelyAtEveryGaze) {
  auto open = eye_hits(deformed({}));
  EXPECT_GT(open["irises"] + open["pupils"], 20) << "the open eyes show no iris";
  for (double h : {-1.0, 0.0, 1.0})
    for (double w : {-1.0, 0.0, 1.0})
      for (double pupil : {0.0, 1.0}) {
        auto closed = eye_hits(deformed({{"eyelid", 0}, {"gazeheight", h}, {"gazewidth", w}, {"pupil", pupil}}));
        EXPECT_EQ(closed["sclera"] + closed["irises"] + closed["pupils"], 0)
            << "gaze " << h << "," << w << ": the closed lid shows the eye";
        EXPECT_EQ(closed[""], 0) << "a ray passed through the closed eye";
      }
}

TEST(Deform, NothingInsideTheMouthShowsWhenItIsClosed) {
  std::map<std::string, int> hits;
  const DeformedMesh mesh = deformed({});
  for (float x = -2.5f; x <= 2.5f; x += 0.1f)
    for (float y = -5.5f; y <= -3.0f; y += 0.05f)
      ++hits[test::first_hit_surface(model(), mesh.positions, vec3(x, y, 30.0f), vec3(0, 0, -1))];
  EXPECT_EQ(hits["upper_teeth"] + hits["lower_teeth"] + hits["tongue"], 0);
  EXPECT_GT(hits["lips"], 100);
}

// Triangle orientation relative to rest: a morph, the jaw or an eye turn never flips one.
TEST(Deform, ASweepOverEveryParameterGivesNoNaNAndNoInvertedTriangle) {
  const auto& indices = model().indices;
  auto normal_of = [&](const std::vector<vec3>& p, size_t t) {
    return glm::cross(p[indices[t + 1]] - p[indices[t]], p[indices[t + 2]] - p[indices[t]]);
  };
  // The lashes are strands drawn as two-sided ribbons: they have no outside to turn away from,
  // and a lash bending down with the closing lid may pass edge-on.
  const Surface* lashes =
      model().find_surface("eyelashes") >= 0 ? &model().surfaces[size_t(model().find_surface("eyelashes"))] : nullptr;
  auto a_lash = [&](size_t t) {
    return lashes && t >= lashes->first_index && t < lashes->first_index + lashes->index_count;
  };
  for (const Parameter& parameter : model().parameters) {
    for (int step = 0; step <= 10; ++step) {
      const double value = parameter.min + (parameter.max - parameter.min) * step / 10.0;
      const DeformedMesh mesh = deformed({{parameter.name, value}});
      for (size_t v = 0; v < mesh.positions.size(); ++v) {
        ASSERT_TRUE(std::isfinite(mesh.positions[v].x + mesh.positions[v].y + mesh.positions[v].z)) << parameter.name;
        ASSERT_TRUE(std::isfinite(mesh.normals[v].x + mesh.normals[v].y + mesh.normals[v].z)) << parameter.name;
      }
      // A parameter that turns a root joint alone moves everything rigidly (the default rig's head
      // turns bend the neck instead).
      const bool rigid_head = parameter.morphs.empty() && parameter.rotations.size() == 1 &&
                              model().joints[size_t(parameter.rotations[0].joint)].parent < 0;
      for (size_t t = 0; t < indices.size(); t += 3) {
        const vec3 rest = normal_of(model().rest_positions, t);
        if (glm::length(rest) < 1e-6f || a_lash(t)) continue;  // degenerate at rest (closed mouth pouch)
        const vec3 now = normal_of(mesh.positions, t);
        if (rigid_head) {
          ASSERT_NEAR(glm::length(now), glm::length(rest), 1e-3f * glm::length(rest) + 1e-6f) << parameter.name;
        } else {
          ASSERT_GT(glm::dot(glm::normalize(now), glm::normalize(rest)), 0.0f)
              << parameter.name << "=" << value << " inverts triangle " << t / 3 << " at "
              << glm::to_string(model().rest_positions[indices[t]]) << " "
              << glm::to_string(model().rest_positions[indices[t + 1]]) << " "
              << glm::to_string(model().rest_positions[indices[t + 2]]) << " -> "
              << glm::to_string(mesh.positions[indices[t]]) << " " << glm::to_string(mesh.positions[indices[t + 1]])
              << " " << glm::to_string(mesh.positions[indices[t + 2]]);
        }
      }
    }
  }
}

// How much each joint moves vertex v; `mirrored` swaps the left and right eye.
std::vector<float> influence(uint32_t v, bool mirrored = false) {
  std::vector<float> result(model().joints.size(), 0.0f);
  for (int k = 0; k < kInfluencesPerVertex; ++k) result[model().joint_indices[v][k]] += model().joint_weights[v][k];
  if (mirrored) std::swap(result[size_t(model().find_joint("eye_r"))], result[size_t(model().find_joint("eye_l"))]);
  return result;
}
float influence_distance(const std::vector<float>& a, const std::vector<float>& b) {
  float sum = 0.0f;
  for (size_t j = 0; j < a.size(); ++j) sum += (a[j] - b[j]) * (a[j] - b[j]);
  return std::sqrt(sum);
}

TEST(Deform, SymmetricParametersKeepTheFaceSymmetric) {
  // Mirror partners at rest: the asset is built symmetric.
  std::vector<uint32_t> mirror(model().vertex_count(), UINT32_MAX);
  for (const Surface& s : model().surfaces)
    for (uint32_t a = s.first_vertex; a < s.first_vertex + s.vertex_count; ++a) {
      const vec3 m = model().rest_positions[a] * vec3(-1, 1, 1);
      // Where points coincide (the closed lips), the partner also follows the same joints.
      float best = 1e-3f;
      for (uint32_t b = s.first_vertex; b < s.first_vertex + s.vertex_count; ++b) {
        const float d =
            glm::distance(model().rest_positions[b], m) + influence_distance(influence(a, true), influence(b));
        if (d < best) {
          best = d;
          mirror[a] = b;
        }
      }
    }
  size_t unpaired = 0;
  for (uint32_t m : mirror) unpaired += m == UINT32_MAX;
  EXPECT_EQ(unpaired, 0u) << "vertices without a mirror partner at rest";
  for (const char* p : {"xangle", "jawangle", "lipwidth", "smile", "upperlip", "eyebrow", "browinner", "browsqueeze",
                        "eyelid", "gazeheight", "pupil"}) {
    const Parameter& parameter = model().parameters[size_t(model().find_parameter(p))];
    for (double value : {parameter.min, parameter.max}) {
      const DeformedMesh mesh = deformed({{p, value}});
      float worst = 0;
      for (uint32_t a = 0; a < mirror.size(); ++a)
        if (mirror[a] != UINT32_MAX)
          worst = std::max(worst, glm::distance(mesh.positions[a] * vec3(-1, 1, 1), mesh.positions[mirror[a]]));
      EXPECT_LT(worst, 2e-3f) << p << "=" << value << " breaks the symmetry by " << worst << " cm";
    }
  }
}

TEST(Deform, NormalsAreUnitLengthAndSharedAcrossSplits) {
  const DeformedMesh mesh = deformed({{"smile", 1}, {"jawangle", 10}});
  for (size_t v = 0; v < mesh.normals.size(); ++v) {
    ASSERT_NEAR(glm::length(mesh.normals[v]), 1.0f, 1e-4f);
    ASSERT_EQ(mesh.normals[v], mesh.normals[model().normal_group[v]]) << "seam at vertex " << v;
  }
  // The skin/lips boundary is one point in two surfaces: one normal group.
  std::set<uint32_t> skin_groups;
  for (uint32_t v : test::surface_vertices(model(), "skin")) skin_groups.insert(model().normal_group[v]);
  size_t shared = 0;
  for (uint32_t v : test::surface_vertices(model(), "lips")) shared += skin_groups.count(model().normal_group[v]);
  EXPECT_GT(shared, 10u);
}

TEST(Deform, NormalsMatchAFullRecomputationInEveryPose) {
  // deform() recomputes only where the shape changed and turns rigid parts' rest normals;
  // the result must equal recomputing every normal from the deformed positions.
  for (const Expression& e : test::default_expressions().expressions()) {
    ParameterValues values = *apply_named_values(model(), e.values, {{"yangle", 25}, {"gazewidth", 0.5}});
    const DeformedMesh mesh = *deform(model(), values);
    std::vector<vec3> full(mesh.normals.size());
    compute_normals_into(model(), mesh.positions, full);
    for (size_t v = 0; v < full.size(); ++v)
      ASSERT_LT(glm::distance(full[v], mesh.normals[v]), 1e-4f) << e.name << " vertex " << v;
  }
  EXPECT_LT(model().plan.recomputed_triangles.size(), model().triangle_count()) << "nothing is rigid";
}

TEST(Deform, NormalsMatchAFullRecomputationInRandomPosesAndAtTheCorners) {
  // The polynomial normals (every morph weight, alone and in pairs) and the recomputed ones
  // around the jaw, against recomputing every normal: random poses over every parameter's
  // whole range, and every parameter at its minimum, then at its maximum.
  std::vector<ParameterValues> poses;
  std::mt19937 random(20261212);
  for (int i = 0; i < 40; ++i) {
    ParameterValues values = default_parameters(model());
    for (size_t p = 0; p < values.size(); ++p)
      values[p] = std::uniform_real_distribution<double>(model().parameters[p].min, model().parameters[p].max)(random);
    poses.push_back(values);
  }
  for (const bool at_max : {false, true}) {
    ParameterValues values = default_parameters(model());
    for (size_t p = 0; p < values.size(); ++p)
      values[p] = at_max ? model().parameters[p].max : model().parameters[p].min;
    poses.push_back(values);
  }
  for (size_t i = 0; i < poses.size(); ++i) {
    const DeformedMesh mesh = *deform(model(), poses[i]);
    std::vector<vec3> full(mesh.normals.size());
    compute_normals_into(model(), mesh.positions, full);
    // Float rounding of the pair terms: up to 1.6e-4 where a lip vertex has nine morphs (the
    // speech shapes) and a small triangle; 0.01°, far below what shading shows.
    for (size_t v = 0; v < full.size(); ++v)
      ASSERT_LT(glm::distance(full[v], mesh.normals[v]), 3e-4f) << "pose " << i << " vertex " << v;
  }
  EXPECT_GT(model().plan.polynomial_groups, 0u);
  EXPECT_FALSE(model().plan.normal_terms.empty());
}

// Positions by the textbook formula, in double precision: every morph target's weighted deltas
// over the rest pose, then Σ_k weight_k · global_k(p) over the vertex's joint influences, with
// each joint's global pose composed from its parents' (docs/architecture.md, the face model). Nothing of DeformPlan.
std::vector<glm::dvec3> reference_positions(const FaceModel& m, const ParameterValues& values) {
  std::vector<glm::dvec3> p(m.rest_positions.begin(), m.rest_positions.end());
  for (size_t i = 0; i < m.parameters.size(); ++i)
    for (const MorphDriver& driver : m.parameters[i].morphs) {
      const double weight = driver.weight_at(values[i]);
      const MorphTarget& target = m.targets[size_t(driver.target)];
      for (size_t k = 0; k < target.vertices.size(); ++k)
        p[target.vertices[k]] += weight * glm::dvec3(target.deltas[k]);
    }
  std::vector<glm::dmat4> global(m.joints.size());
  for (size_t j = 0; j < m.joints.size(); ++j) {
    glm::dmat4 turn(1.0);
    for (size_t i = 0; i < m.parameters.size(); ++i)
      for (const RotationDriver& driver : m.parameters[i].rotations)
        if (size_t(driver.joint) == j)
          turn = turn * glm::rotate(glm::dmat4(1.0), glm::radians(values[i] * driver.degrees_per_unit),
                                    glm::dvec3(driver.axis));
    const glm::dvec3 pivot(m.joints[j].pivot);
    const glm::dmat4 local = glm::translate(glm::dmat4(1.0), pivot) * turn * glm::translate(glm::dmat4(1.0), -pivot);
    global[j] = m.joints[j].parent < 0 ? local : global[size_t(m.joints[j].parent)] * local;
  }
  for (size_t v = 0; v < p.size(); ++v) {
    glm::dvec3 skinned(0.0);
    for (int k = 0; k < kInfluencesPerVertex; ++k)
      skinned += double(m.joint_weights[v][k]) * glm::dvec3(global[m.joint_indices[v][k]] * glm::dvec4(p[v], 1.0));
    p[v] = skinned;
  }
  return p;
}

std::vector<ParameterValues> random_poses(const FaceModel& m, int count, unsigned seed) {
  std::mt19937 random(seed);
  std::vector<ParameterValues> poses;
  for (int i = 0; i < count; ++i) {
    ParameterValues values = default_parameters(m);
    for (size_t p = 0; p < values.size(); ++p)
      values[p] = std::uniform_real_distribution<double>(m.parameters[p].min, m.parameters[p].max)(random);
    poses.push_back(values);
  }
  return poses;
}

// Largest distance between deform()'s positions and the reference over the poses, and the
// largest distance between its normals and a recomputation from its positions.
std::pair<double, double> worst_errors(const FaceModel& m, const std::vector<ParameterValues>& poses) {
  double position = 0.0, normal = 0.0;
  for (const ParameterValues& values : poses) {
    const DeformedMesh mesh = *deform(m, values);
    const std::vector<glm::dvec3> expected = reference_positions(m, values);
    std::vector<vec3> full(mesh.normals.size());
    compute_normals_into(m, mesh.positions, full);
    for (size_t v = 0; v < expected.size(); ++v) {
      position = std::max(position, glm::distance(glm::dvec3(mesh.positions[v]), expected[v]));
      normal = std::max(normal, double(glm::distance(full[v], mesh.normals[v])));
    }
  }
  return {position, normal};
}

// Model units are centimetres and the head is about 25 across: float rounding stays far below
// 1e-4 (one micrometre), while any wrong transform or weight moves vertices by millimetres.
constexpr double kSameSpot = 1e-4;

TEST(Deform, PositionsMatchLinearBlendSkinningOfTheMorphedRestPose) {
  auto poses = random_poses(model(), 30, 7);
  poses.push_back(test::with(model(), {}));
  const auto [position, normal] = worst_errors(model(), poses);
  EXPECT_LT(position, kSameSpot);
  EXPECT_LT(normal, 1e-4);
  // The default rig takes the fast paths (a joint blended with its parent: the jaw and eyes
  // with the head) but in the neck, whose vertices blend the body, the neck and the head (and
  // under the chin the jaw too): those are blended aside.
  EXPECT_LT(model().plan.blended_vertices.size(), 1000u);
  for (uint32_t v : model().plan.blended_vertices) {
    std::set<std::string> joints;
    for (int k = 0; k < kInfluencesPerVertex; ++k)
      if (model().joint_weights[v][k] > 0.0f) joints.insert(model().joints[model().joint_indices[v][k]].name);
    EXPECT_GE(joints.size(), 3u) << v;
    EXPECT_TRUE(joints.count("neck")) << v;
  }
  EXPECT_FALSE(model().plan.child_blends.empty());
}

TEST(Deform, RigsWithoutAFastPathDeformAsTheTextbookSays) {
  // A copy of the default rig with influences that the plan moves aside, one by one: three joints
  // at once, two siblings and a lone influence of weight 0.9; and beside them a grandchild of the
  // head (a chin joint under the jaw, turned by smile) followed alone and blended with the jaw,
  // which the plan moves in the jaw's frame.
  FaceModel rig = model();
  const int head = rig.find_joint("head"), jaw = rig.find_joint("jaw");
  const int eye_r = rig.find_joint("eye_r"), eye_l = rig.find_joint("eye_l");
  rig.joints.push_back({"chin", jaw, rig.joints[size_t(jaw)].pivot + glm::vec3(0.0f, -3.0f, 4.0f)});
  const int chin = int(rig.joints.size()) - 1;
  rig.parameters[size_t(rig.find_parameter("smile"))].rotations.push_back({chin, glm::vec3(0, 0, 1), 12.0});
  const std::vector<uint32_t> skin = test::surface_vertices(rig, "skin");
  for (size_t k = 0; k < skin.size(); ++k) {
    const uint32_t v = skin[k];
    switch (k % 5) {
      case 0:
        rig.joint_indices[v] = {head, jaw, eye_r, 0}, rig.joint_weights[v] = {0.5f, 0.3f, 0.2f, 0.0f};
        break;
      case 1:
        rig.joint_indices[v] = {eye_r, eye_l, 0, 0}, rig.joint_weights[v] = {0.6f, 0.4f, 0.0f, 0.0f};
        break;
      case 2:
        rig.joint_indices[v] = {uint8_t(chin), 0, 0, 0}, rig.joint_weights[v] = {1.0f, 0.0f, 0.0f, 0.0f};
        break;
      case 3:
        rig.joint_indices[v] = {uint8_t(chin), jaw, 0, 0}, rig.joint_weights[v] = {0.7f, 0.3f, 0.0f, 0.0f};
        break;
      default:
        rig.joint_indices[v] = {jaw, 0, 0, 0}, rig.joint_weights[v] = {0.9f, 0.0f, 0.0f, 0.0f};
    }
  }
  rig.finalize();
  size_t aside = 0;
  for (size_t k = 0; k < skin.size(); ++k) aside += k % 5 == 2 || k % 5 == 3 ? 0 : 1;
  EXPECT_EQ(rig.plan.blended_vertices.size(), aside + model().plan.blended_vertices.size());
  const auto [position, normal] = worst_errors(rig, random_poses(rig, 20, 11));
  EXPECT_LT(position, kSameSpot);
  EXPECT_LT(normal, 1e-4);
}

TEST(Deform, ManyThreadsShareOneModel) {
  const DeformedMesh expected = deformed({{"smile", 0.7}, {"eyelid", 0.3}, {"zangle", 10}});
  std::atomic<int> mismatches = 0;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&] {
      std::vector<vec3> positions(model().vertex_count()), normals(model().vertex_count());
      const ParameterValues values = test::with(model(), {{"smile", 0.7}, {"eyelid", 0.3}, {"zangle", 10}});
      for (int i = 0; i < 20; ++i) {
        if (!deform_into(model(), values, positions, normals).ok() || positions != expected.positions ||
            normals != expected.normals)
          ++mismatches;
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(mismatches, 0);
}

TEST(Deform, InvalidInputIsAnErrorAndLeavesTheOutputsAlone) {
  std::vector<vec3> positions(model().vertex_count(), vec3(7.0f)), normals(model().vertex_count(), vec3(7.0f));
  ParameterValues values = default_parameters(model());
  values[size_t(model().find_parameter("jawangle"))] = 30;
  Status status = deform_into(model(), values, positions, normals);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.error().code, ErrorCode::invalid_input);
  EXPECT_EQ(status.error().message, "parameter 'jawangle': value 30 is outside its range 0..25");
  EXPECT_EQ(positions[0], vec3(7.0f));
  values[size_t(model().find_parameter("jawangle"))] = std::nan("");
  EXPECT_EQ(deform_into(model(), values, positions, normals).error().message,
            "parameter 'jawangle': value NaN is not a finite number (range 0..25)");
  std::vector<vec3> small(3);
  EXPECT_EQ(deform_into(model(), default_parameters(model()), small, normals).error().message,
            "deform: output buffers need " + std::to_string(model().vertex_count()) +
                " elements, got 3 positions and " + std::to_string(model().vertex_count()) + " normals");
  EXPECT_EQ(DeformJob{}.validate().error().message, "deform: no model");
}

}  // namespace
}  // namespace mien
