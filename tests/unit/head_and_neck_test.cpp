// The default head as a whole head: a neck that bends with it, a closed back and top, and hair
// that hides the scalp (docs/model.md, "The head and neck"). Every check runs at every
// combination of the head rotations' extremes and midpoints.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include "mien/model/deform.hpp"
#include "mien/model/geometry.hpp"
#include "mien/model/parameters.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using glm::vec3;

using test::model;  // (test_support.hpp)

// xangle, yangle and zangle at their minimum, midpoints, default and maximum: 125 poses.
std::vector<ParameterValues> rotation_poses() {
  std::vector<ParameterValues> poses;
  const char* names[3] = {"xangle", "yangle", "zangle"};
  const double steps[5] = {0.0, 0.25, 0.5, 0.75, 1.0};
  for (double x : steps)
    for (double y : steps)
      for (double z : steps) {
        ParameterValues values = default_parameters(model());
        const double fractions[3] = {x, y, z};
        for (int k = 0; k < 3; ++k) {
          const Parameter& p = model().parameters[size_t(model().find_parameter(names[k]))];
          values[size_t(model().find_parameter(names[k]))] = p.min + (p.max - p.min) * fractions[k];
        }
        poses.push_back(values);
      }
  return poses;
}

std::string describe(const ParameterValues& values) {
  std::string out;
  for (const char* name : {"xangle", "yangle", "zangle"})
    out += std::string(name) + "=" + format_number(values[size_t(model().find_parameter(name))]) + " ";
  return out;
}

// The triangles of some surfaces, as vertex triples.
std::vector<std::array<uint32_t, 3>> triangles_of(std::initializer_list<const char*> surfaces) {
  std::vector<std::array<uint32_t, 3>> out;
  for (const char* name : surfaces) {
    const Surface& s = model().surfaces[size_t(model().find_surface(name))];
    for (uint32_t i = s.first_index; i < s.first_index + s.index_count; i += 3)
      out.push_back({model().indices[i], model().indices[i + 1], model().indices[i + 2]});
  }
  return out;
}

// The joint that carries vertex v most.
int main_joint(uint32_t v) {
  int best = 0;
  for (int k = 1; k < kInfluencesPerVertex; ++k)
    if (model().joint_weights[v][k] > model().joint_weights[v][best]) best = k;
  return model().joint_indices[v][best];
}

TEST(HeadAndNeck, TheHeadHasANeckDownToTheCollarAndTheStartOfTheShoulders) {
  for (const char* surface : {"head", "hair", "shirt"}) EXPECT_GE(model().find_surface(surface), 0) << surface;
  // The skin goes on below the chin down to the collar, where the shirt begins; the shoulders
  // start below it, wider than the head.
  const std::vector<uint32_t> head = test::surface_vertices(model(), "head");
  const std::vector<uint32_t> shirt = test::surface_vertices(model(), "shirt");
  float chin = INFINITY, skin_bottom = INFINITY, shirt_width = 0, head_width = 0;
  for (uint32_t v : test::surface_vertices(model(), "skin")) chin = std::min(chin, model().rest_positions[v].y);
  for (uint32_t v : head) {
    skin_bottom = std::min(skin_bottom, model().rest_positions[v].y);
    head_width = std::max(head_width, std::abs(model().rest_positions[v].x));
  }
  for (uint32_t v : shirt) shirt_width = std::max(shirt_width, std::abs(model().rest_positions[v].x));
  EXPECT_LT(skin_bottom, chin - 5.0f) << "a neck below the chin";
  EXPECT_GT(shirt_width, head_width) << "the shoulders begin";
}

TEST(HeadAndNeck, TheHeadNeckAndShirtAreClosedButWhereTheFaceJoinsThem) {
  // Every edge of the head (scalp and neck) and the shirt (with its cut) is shared by two of
  // their triangles, welded copies counting as one point, except along the face oval, where the
  // face's skin takes over: so no seam between the neck and the head, or the neck and the shirt,
  // is open, and the bust is closed at its cut.
  const auto& group = model().normal_group;
  std::map<std::pair<uint32_t, uint32_t>, int> uses;
  for (const auto& t : triangles_of({"head", "shirt"}))
    for (int k = 0; k < 3; ++k) ++uses[std::minmax(group[t[size_t(k)]], group[t[size_t((k + 1) % 3)]])];
  std::set<std::pair<uint32_t, uint32_t>> skin_edges;
  for (const auto& t : triangles_of({"skin"}))
    for (int k = 0; k < 3; ++k) skin_edges.insert(std::minmax(group[t[size_t(k)]], group[t[size_t((k + 1) % 3)]]));
  size_t open = 0, on_the_face = 0;
  for (const auto& [edge, count] : uses) {
    EXPECT_LE(count, 2) << "an edge of three triangles";
    if (count == 1) (skin_edges.count(edge) ? on_the_face : open) += 1;
  }
  EXPECT_EQ(open, 0u);
  EXPECT_GT(on_the_face, 30u) << "the head meets the face all along its oval";
}

TEST(HeadAndNeck, NoTriangleInvertsAndNoSeamTearsAtAnyRotation) {
  // A triangle inverts when its normal turns more than 90° from its rest normal carried by the
  // joint that carries it most. No edge of the skin (face, head, neck and shirt) stretches past
  // kTear times or shrinks below kFold times its rest length: the seams stay closed.
  constexpr float kTear = 1.8f, kFold = 0.4f;
  const auto triangles = triangles_of({"skin", "lips", "head", "hair", "shirt", "ears", "eyebrows"});
  const auto skin = triangles_of({"skin", "head", "shirt"});
  for (const ParameterValues& pose : rotation_poses()) {
    const auto mesh = deform(model(), pose);
    ASSERT_TRUE(mesh.ok());
    const std::vector<glm::mat4> joints = joint_transforms(model(), pose);
    const auto& p = mesh->positions;
    const auto& rest = model().rest_positions;
    size_t inverted = 0;
    for (const auto& t : triangles) {
      const vec3 before = glm::cross(rest[t[1]] - rest[t[0]], rest[t[2]] - rest[t[0]]);
      if (glm::length(before) < 1e-8f) continue;
      const vec3 carried = glm::mat3(joints[size_t(main_joint(t[0]))]) * before;
      const vec3 now = glm::cross(p[t[1]] - p[t[0]], p[t[2]] - p[t[0]]);
      inverted += glm::dot(now, carried) <= 0.0f;
    }
    EXPECT_EQ(inverted, 0u) << describe(pose);
    float most = 1.0f, least = 1.0f;
    for (const auto& t : skin)
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = t[size_t(k)], b = t[size_t((k + 1) % 3)];
        const float ratio = glm::distance(p[a], p[b]) / glm::distance(rest[a], rest[b]);
        most = std::max(most, ratio);
        least = std::min(least, ratio);
      }
    EXPECT_LT(most, kTear) << describe(pose);
    EXPECT_GT(least, kFold) << describe(pose);
  }
}

// Where the ray from `origin` along `direction` (unit) crosses a triangle, the farthest crossing.
std::optional<float> farthest_crossing(const std::vector<vec3>& positions,
                                       const std::vector<std::array<uint32_t, 3>>& triangles, vec3 origin,
                                       vec3 direction) {
  std::optional<float> best;
  for (const auto& t : triangles) {
    const auto crossing = ray_crosses_triangle(origin, direction, positions[t[0]], positions[t[1]], positions[t[2]]);
    if (crossing && crossing->distance > 0.0f && (!best || crossing->distance > *best)) best = crossing->distance;
  }
  return best;
}

TEST(HeadAndNeck, TheHairHidesTheScalpAtEveryRotation) {
  // Seen from inside the skull, every point of skin (face, scalp, neck) that lies toward the hair
  // lies under it, at every rotation: the hair is a shell over the scalp and the neck never rises
  // through it. Measured in the head's own frame, where the hair is still.
  const std::vector<uint32_t> hair_vertices = test::surface_vertices(model(), "hair");
  vec3 low(INFINITY), high(-INFINITY);
  for (uint32_t v : hair_vertices) {
    low = glm::min(low, model().rest_positions[v]);
    high = glm::max(high, model().rest_positions[v]);
  }
  const vec3 inside(0.5f * (low.x + high.x), glm::mix(low.y, high.y, 0.3f), 0.5f * (low.z + high.z));
  // The hair's outside: the triangles that face away from the inside. Its edge, which turns in
  // to sink into the skin along the hairline, is left out: skin just past the hairline shows.
  std::vector<std::array<uint32_t, 3>> hair;
  for (const auto& t : triangles_of({"hair"})) {
    const auto& r = model().rest_positions;
    const vec3 n = glm::normalize(glm::cross(r[t[1]] - r[t[0]], r[t[2]] - r[t[0]]));
    if (glm::dot(n, glm::normalize((r[t[0]] + r[t[1]] + r[t[2]]) / 3.0f - inside)) > 0.5f) hair.push_back(t);
  }
  std::vector<uint32_t> skin = test::surface_vertices(model(), "skin");
  for (const char* s : {"head"})
    for (uint32_t v : test::surface_vertices(model(), s)) skin.push_back(v);
  const int head = model().find_joint("head");
  size_t checked = 0;
  for (const ParameterValues& pose : rotation_poses()) {
    const auto mesh = deform(model(), pose);
    ASSERT_TRUE(mesh.ok());
    const glm::mat4 to_head = glm::inverse(joint_transforms(model(), pose)[size_t(head)]);
    size_t showing = 0;
    for (uint32_t v : skin) {
      const vec3 p = vec3(to_head * glm::vec4(mesh->positions[v], 1.0f));
      const vec3 direction = glm::normalize(p - inside);
      const auto over = farthest_crossing(model().rest_positions, hair, inside, direction);
      if (!over) continue;
      ++checked;
      // A tenth of a millimetre: rounding where the hair meets the skin, nothing one could see.
      showing += *over < glm::distance(p, inside) - 0.01f;
    }
    EXPECT_EQ(showing, 0u) << describe(pose);
  }
  EXPECT_GT(checked, 125u * 200u) << "the hair covers a good part of the scalp";
}

}  // namespace
}  // namespace mien
