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

#include "mien/media/image.hpp"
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

// The rig's head turns (what the camera fit and the contact sheet's bust cells go by): the three
// rotations turn the neck and head; the jaw and gaze turn joints that ride on the head.
TEST(HeadAndNeck, TheHeadTurnsAreTheParametersThatTurnTheOutermostJoint) {
  std::vector<std::string> names;
  for (size_t p : model().head_turning_parameters()) names.push_back(model().parameters[p].name);
  EXPECT_EQ(names, (std::vector<std::string>{"xangle", "yangle", "zangle"}));
  const std::vector<bool> turned = model().turned_joints();
  for (const char* joint : {"neck", "head", "jaw", "eye_l", "eye_r"})
    EXPECT_TRUE(turned[size_t(model().find_joint(joint))]) << joint << " is turned by a parameter";
  const size_t neck = size_t(model().find_joint("neck")), head = size_t(model().find_joint("head"));
  EXPECT_TRUE(model().joint_below(head, neck));
  EXPECT_TRUE(model().joint_below(size_t(model().find_joint("jaw")), neck));
  EXPECT_FALSE(model().joint_below(neck, head));
  EXPECT_FALSE(model().joint_below(head, head)) << "a joint is not below itself";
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

namespace mien {
namespace {

// The seam where the face's skin meets the head's: the points (normal groups) the two surfaces
// share; and the band about it: the skin's triangles on the seam and the head's within `reach`
// cm of it (the grid's first rows, where the head turns away from the face).
struct SeamBand {
  std::set<uint32_t> seam;
  std::vector<std::array<uint32_t, 3>> triangles;
};
SeamBand seam_band(float reach) {
  const auto skin = triangles_of({"skin"}), head = triangles_of({"head"});
  std::set<uint32_t> skin_groups, head_groups;
  for (const auto& t : skin)
    for (uint32_t v : t) skin_groups.insert(model().normal_group[v]);
  for (const auto& t : head)
    for (uint32_t v : t) head_groups.insert(model().normal_group[v]);
  SeamBand band;
  std::set_intersection(skin_groups.begin(), skin_groups.end(), head_groups.begin(), head_groups.end(),
                        std::inserter(band.seam, band.seam.begin()));
  auto near_seam = [&](uint32_t v, float within) {
    for (uint32_t s : band.seam)
      if (glm::distance(model().rest_positions[v], model().rest_positions[s]) <= within) return true;
    return false;
  };
  for (const auto& t : skin)
    if (near_seam(t[0], 0.0f) || near_seam(t[1], 0.0f) || near_seam(t[2], 0.0f)) band.triangles.push_back(t);
  for (const auto& t : head)
    if (near_seam(t[0], reach) || near_seam(t[1], reach) || near_seam(t[2], reach)) band.triangles.push_back(t);
  return band;
}

// The largest turn of the face normal between two triangles that share an edge (by point, so
// across the surfaces' seam too), in degrees, and where.
struct Turn {
  float degrees = 0.0f;
  vec3 at{0.0f};
};
Turn largest_turn(const std::vector<std::array<uint32_t, 3>>& triangles, const std::vector<vec3>& positions) {
  std::map<std::pair<uint32_t, uint32_t>, std::vector<vec3>> by_edge;
  for (const auto& t : triangles) {
    const vec3 n = glm::normalize(glm::cross(positions[t[1]] - positions[t[0]], positions[t[2]] - positions[t[0]]));
    for (int k = 0; k < 3; ++k) {
      uint32_t a = model().normal_group[t[size_t(k)]], b = model().normal_group[t[size_t((k + 1) % 3)]];
      by_edge[{std::min(a, b), std::max(a, b)}].push_back(n);
    }
  }
  Turn worst;
  for (const auto& [edge, normals] : by_edge)
    for (size_t i = 0; i < normals.size(); ++i)
      for (size_t j = i + 1; j < normals.size(); ++j) {
        const float d = glm::degrees(std::acos(std::clamp(glm::dot(normals[i], normals[j]), -1.0f, 1.0f)));
        if (d > worst.degrees) worst = {d, 0.5f * (positions[edge.first] + positions[edge.second])};
      }
  return worst;
}

// The seam where MediaPipe's face mask meets the builder's head, from ear to chin. Its first
// rows used to fold out past the jaw's angle and back, and neighbouring columns left the oval
// 30° apart: a ridge with dark streaks along the jaw, worst in three-quarter views. At rest, two
// neighbouring triangles in the band turned by up to 45°, in every preset by 45–55°. Now: no
// more than 30° at rest and with the lips alone moved (the face's own chin turns 27° between
// MediaPipe's triangles), no more than 45° in any preset. A jaw opened wide and the head turned
// to its extremes still fold the skin under the jaw (docs/model.md says by how much).
// The copies of one point (texture seams, surfaces meeting) are that point bit for bit: the same
// rest position, joint weights and morph deltas. A rasteriser is watertight only along edges whose
// ends are identical; the hair's seam copies differed in the last bits and showed the scalp
// through a broken one-pixel line down the back of the head.
TEST(HeadAndNeck, EveryCopyOfAPointIsThatPointExactly) {
  const auto& group = model().normal_group;
  size_t copies = 0;
  for (uint32_t v = 0; v < model().vertex_count(); ++v) {
    const uint32_t g = group[v];
    if (g == v) continue;
    ++copies;
    ASSERT_EQ(model().rest_positions[v], model().rest_positions[g]) << "vertex " << v << " and " << g;
    ASSERT_EQ(model().joint_weights[v], model().joint_weights[g]) << "vertex " << v << " and " << g;
    ASSERT_EQ(model().joint_indices[v], model().joint_indices[g]) << "vertex " << v << " and " << g;
  }
  EXPECT_GT(copies, 100u) << "the seams are there";
  for (const MorphTarget& t : model().targets) {
    std::map<uint32_t, glm::vec3> delta;
    for (size_t i = 0; i < t.vertices.size(); ++i) delta[t.vertices[i]] = t.deltas[i];
    for (uint32_t v = 0; v < model().vertex_count(); ++v) {
      const uint32_t g = group[v];
      if (g == v) continue;
      const glm::vec3 a = delta.count(v) ? delta[v] : glm::vec3(0), b = delta.count(g) ? delta[g] : glm::vec3(0);
      ASSERT_EQ(a, b) << t.name << ": vertex " << v << " and " << g;
    }
  }
}

TEST(HeadAndNeck, TheJawSeamHasNoRidge) {
  const SeamBand band = seam_band(3.0f);
  ASSERT_GT(band.seam.size(), 30u);
  ASSERT_GT(band.triangles.size(), 500u);
  auto largest_in = [&](const ParameterValues& values) {
    const auto mesh = deform(model(), values);
    EXPECT_TRUE(mesh.ok());
    return mesh.ok() ? largest_turn(band.triangles, mesh->positions) : Turn{};
  };
  for (const NamedValues& pose : std::vector<NamedValues>{
           {}, {{"smile", 1}}, {{"smile", -1}, {"lipwidth", -1}}, {{"lipround", 1}}, {{"lippress", 1}}}) {
    std::string named;
    for (const auto& [name, value] : pose) named += name + "=" + format_number(value) + " ";
    const Turn turn = largest_in(test::with(model(), pose));
    EXPECT_LE(turn.degrees, 30.0f) << named << "at (" << turn.at.x << ", " << turn.at.y << ", " << turn.at.z << ")";
  }
  for (const Expression& e : test::default_expressions().expressions()) {
    const Turn turn = largest_in(e.values);
    EXPECT_LE(turn.degrees, 45.0f) << e.name << " at (" << turn.at.x << ", " << turn.at.y << ", " << turn.at.z << ")";
  }
  // The head's rows leave the oval evenly: none is crowded against the next (rows a millimetre
  // apart between columns a centimetre apart made slivers).
  for (const auto& t : band.triangles)
    for (int k = 0; k < 3; ++k) {
      const float e =
          glm::distance(model().rest_positions[t[size_t(k)]], model().rest_positions[t[size_t((k + 1) % 3)]]);
      EXPECT_GT(e, 0.05f) << "a sliver edge in the seam band";
    }
}

// What the skin's texture shows at the hairline: skin, nothing else. The hairline is where the
// hair's shell meets the face's skin; every texel a skin triangle there samples (its UV footprint,
// two texels wider for the filter and the first mipmap level) is within a little of the skin's
// tone. The texture once carried a decal of scratches there, which showed as red streaks under
// the fringe in every picture.
TEST(HeadAndNeck, TheHairlineSamplesOnlySkin) {
  const auto skin_png = read_image(test::source_dir() / "core/data/skin.png");
  ASSERT_TRUE(skin_png.ok()) << skin_png.error().message;
  const Image& texture = *skin_png;
  const std::vector<uint32_t> hair = test::surface_vertices(model(), "hair");
  auto near_hair = [&](uint32_t v) {
    for (uint32_t h : hair)
      if (glm::distance(model().rest_positions[v], model().rest_positions[h]) < 1.5f) return true;
    return false;
  };
  const glm::vec3 tone = model().skin_color;
  int triangles = 0, texels = 0, off = 0;
  glm::vec3 worst(0.0f);
  for (const auto& t : triangles_of({"skin"})) {
    if (!near_hair(t[0]) && !near_hair(t[1]) && !near_hair(t[2])) continue;
    ++triangles;
    glm::vec2 uv[3];
    for (int k = 0; k < 3; ++k)
      uv[k] = model().uvs[t[size_t(k)]] * glm::vec2(float(texture.width), float(texture.height));
    constexpr float kFilterReach = 2.0f;  // texels
    const glm::vec2 lo = glm::min(uv[0], glm::min(uv[1], uv[2])) - kFilterReach;
    const glm::vec2 hi = glm::max(uv[0], glm::max(uv[1], uv[2])) + kFilterReach;
    for (int y = std::max(0, int(lo.y)); y <= std::min(texture.height - 1, int(hi.y)); ++y)
      for (int x = std::max(0, int(lo.x)); x <= std::min(texture.width - 1, int(hi.x)); ++x) {
        const glm::vec2 p(float(x) + 0.5f, float(y) + 0.5f);
        // Inside the triangle, or within the filter's reach of one of its edges.
        float distance = INFINITY;
        int sign = 0;
        for (int k = 0; k < 3; ++k) {
          const glm::vec2 a = uv[k], b = uv[(k + 1) % 3], ab = b - a;
          const float side = ab.x * (p.y - a.y) - ab.y * (p.x - a.x);
          sign += side > 0 ? 1 : -1;
          const float f = std::clamp(glm::dot(p - a, ab) / std::max(glm::dot(ab, ab), 1e-9f), 0.0f, 1.0f);
          distance = std::min(distance, glm::distance(p, a + f * ab));
        }
        if (std::abs(sign) != 3 && distance > kFilterReach) continue;
        ++texels;
        const uint8_t* c = texture.pixel(x, y);
        const glm::vec3 colour(c[0] / 255.0f, c[1] / 255.0f, c[2] / 255.0f);
        const glm::vec3 difference = glm::abs(colour - tone);
        worst = glm::max(worst, difference);
        off += std::max(difference.x, std::max(difference.y, difference.z)) > 0.12f;
      }
  }
  EXPECT_GT(triangles, 40);
  EXPECT_GT(texels, 5000);
  EXPECT_EQ(off, 0) << "texels at the hairline that are not skin; the worst differs from the skin's tone by ("
                    << worst.x << ", " << worst.y << ", " << worst.z << ")";
}

}  // namespace
}  // namespace mien
