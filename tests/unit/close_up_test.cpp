// The default head close up (docs/model.md, "Close up"): the eyelids' lashes and margins, and a
// closed eye that reads as closed lids with lashes, not a blank slit of skin.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <vector>

#include <glm/geometric.hpp>

#include "mien/animation/lipsync.hpp"
#include "mien/media/image.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/parameters.hpp"
#include "mien/render/render.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using glm::vec3;
using test::model;

std::vector<uint32_t> vertices(const char* surface) {
  return test::surface_vertices(model(), surface);
}

vec3 eye_centre(int side) {
  return model().joints[size_t(model().find_joint(side == 0 ? "eye_r" : "eye_l"))].pivot;
}

// Which eye a vertex belongs to: the nearer eyeball's.
int side_of(uint32_t v) {
  const vec3 p = model().rest_positions[v];
  return glm::distance(p, eye_centre(0)) < glm::distance(p, eye_centre(1)) ? 0 : 1;
}

DeformedMesh deformed(const NamedValues& values) {
  auto mesh = deform(model(), test::with(model(), values));
  EXPECT_TRUE(mesh.ok());
  return mesh.ok() ? std::move(mesh).value() : DeformedMesh{};
}

// The lashes ride on the lid's edge: as the lid closes they come down with it, never into the
// eyeball; the margin (the lid's thickness) stays between the eyeball and the lid's shell.
TEST(CloseUp, EachLidHasLashesAndAMarginThatCloseWithIt) {
  const auto lashes = vertices("eyelashes"), margins = vertices("lid_margins"), lids = vertices("eyelids");
  ASSERT_GT(lashes.size(), 60u);
  ASSERT_GT(margins.size(), 20u);
  for (int side = 0; side < 2; ++side) {
    EXPECT_GT(std::count_if(lashes.begin(), lashes.end(), [&](uint32_t v) { return side_of(v) == side; }), 30)
        << "both eyes have lashes";
    EXPECT_GT(std::count_if(lashes.begin(), lashes.end(),
                            [&](uint32_t v) {
                              return side_of(v) == side && model().rest_positions[v].y < eye_centre(side).y - 0.3f;
                            }),
              20)
        << "both eyes have lower lashes";
  }
  // The lower lashes ride the lower lid's skin: a smile that lifts the cheek lifts them.
  for (const NamedValues& pose : std::vector<NamedValues>{{{"smile", 1}}, {{"smile", -1}}, {{"eyebrow", 1}}}) {
    const DeformedMesh mesh = deformed(pose);
    for (uint32_t v : lashes)
      EXPECT_GT(glm::distance(mesh.positions[v], eye_centre(side_of(v))), 1.2f) << "a lash in the eyeball";
  }
  const vec3 down(0, -1, 0);
  float open_lid = 0, open_lash = 0;
  for (const double eyelid : {1.0, 0.75, 0.5, 0.25, 0.0}) {
    const DeformedMesh mesh = deformed({{"eyelid", eyelid}});
    float lid_low = 0, lash_low = 0;  // mean heights
    for (uint32_t v : lids) lid_low += glm::dot(mesh.positions[v], -down);
    for (uint32_t v : lashes) lash_low += glm::dot(mesh.positions[v], -down);
    lid_low /= float(lids.size());
    lash_low /= float(lashes.size());
    if (eyelid == 1.0) {
      open_lid = lid_low;
      open_lash = lash_low;
    } else {
      // The lashes come down by at least as much as the lid's shell does on average (they are on
      // its edge, which moves most).
      EXPECT_GT(open_lash - lash_low, 0.9f * (open_lid - lid_low)) << "eyelid " << eyelid;
    }
    for (uint32_t v : lashes)
      EXPECT_GT(glm::distance(mesh.positions[v], eye_centre(side_of(v))), 1.2f) << "a lash in the eyeball";
    for (uint32_t v : margins) {
      const float r = glm::distance(mesh.positions[v], eye_centre(side_of(v)));
      EXPECT_GT(r, 1.2f) << "the margin in the eyeball, eyelid " << eyelid;
      EXPECT_LT(r, 1.3f) << "the margin off the lid, eyelid " << eyelid;
    }
  }
}

// A closed eye in a close-up: no white or iris shows, and a dark lash line crosses the eye from
// corner to corner. An open one shows the lashes above the iris.
TEST(CloseUp, AClosedEyeReadsAsClosedLidsWithLashes) {
  auto renderer = Renderer::create(test::default_model());
  ASSERT_TRUE(renderer.ok()) << renderer.error().message;
  Scene scene = default_scene(model());
  scene.mode = RenderMode::textured;
  scene.camera.framing = Framing::face;
  constexpr int kSize = 512;
  const glm::mat4 camera = (*renderer)->view_projection(kSize, kSize, scene.camera);
  auto pixel_of = [&](vec3 p) {
    const glm::vec4 clip = camera * glm::vec4(p, 1.0f);
    return glm::vec2((clip.x / clip.w * 0.5f + 0.5f) * kSize, (0.5f - clip.y / clip.w * 0.5f) * kSize);
  };
  // The right eye's opening on the picture, from its sclera's rest footprint.
  glm::vec2 lo(INFINITY), hi(-INFINITY);
  for (uint32_t v : vertices("sclera"))
    if (side_of(v) == 0 && model().rest_positions[v].z > eye_centre(0).z + 0.6f) {
      lo = glm::min(lo, pixel_of(model().rest_positions[v]));
      hi = glm::max(hi, pixel_of(model().rest_positions[v]));
    }
  ASSERT_GT(hi.x - lo.x, 30.0f) << "the eye is large enough in a close-up to judge";
  auto picture = [&](double eyelid) {
    auto image = (*renderer)->render_parameters(test::with(model(), {{"eyelid", eyelid}}), scene, kSize, kSize);
    EXPECT_TRUE(image.ok());
    return image.ok() ? std::move(image).value() : Image{};
  };
  auto luminance = [](const uint8_t* p) { return (0.3f * p[0] + 0.59f * p[1] + 0.11f * p[2]) / 255.0f; };
  const Image closed = picture(0.0);
  // Dark: under half the closed lid's own brightness (the median over the eye's box).
  std::vector<float> around;
  for (int y = int(lo.y) - 10; y <= int(hi.y) + 10; ++y)
    for (int x = int(lo.x); x <= int(hi.x); ++x) around.push_back(luminance(closed.pixel(x, y)));
  std::nth_element(around.begin(), around.begin() + long(around.size() / 2), around.end());
  const float dark_below = 0.5f * around[around.size() / 2];
  int white = 0, iris = 0;
  std::vector<bool> dark_column(size_t(hi.x - lo.x) + 1, false);
  for (int y = int(lo.y) - 10; y <= int(hi.y) + 10; ++y)
    for (int x = int(lo.x); x <= int(hi.x); ++x) {
      const uint8_t* p = closed.pixel(x, y);
      white += p[0] > 200 && p[1] > 200 && p[2] > 190;
      iris += p[1] > p[0] + 10 && p[1] > p[2];
      if (luminance(p) < dark_below) dark_column[size_t(x - int(lo.x))] = true;
    }
  EXPECT_EQ(white, 0) << "the white of a closed eye shows";
  EXPECT_EQ(iris, 0) << "the iris of a closed eye shows";
  const auto dark = std::count(dark_column.begin(), dark_column.end(), true);
  EXPECT_GT(float(dark), 0.7f * float(dark_column.size())) << "no lash line across the closed eye";
  // The closed lid is skin of the same tone as the cheek just under the eye, below the lower
  // lashes (it was a tenth lighter, untextured over the darker textured skin).
  auto mean_luminance = [&](float x0, float x1, float y0, float y1) {
    double sum = 0;
    int n = 0;
    for (int y = int(y0); y <= int(y1); ++y)
      for (int x = int(x0); x <= int(x1); ++x, ++n) sum += luminance(closed.pixel(x, y));
    return sum / std::max(n, 1);
  };
  const float width = hi.x - lo.x, height = hi.y - lo.y;
  const double lid = mean_luminance(lo.x + width / 3, hi.x - width / 3, lo.y + 0.25f * height, lo.y + 0.6f * height);
  const double cheek = mean_luminance(lo.x + width / 3, hi.x - width / 3, hi.y + 12, hi.y + 20);
  EXPECT_NEAR(lid / cheek, 1.0, 0.05) << "the closed lid " << lid << ", the skin under the eye " << cheek;
  // Open: dark lashes along the middle of the upper lid's edge (the margin's footprint).
  glm::vec2 edge_lo(INFINITY), edge_hi(-INFINITY);
  for (uint32_t v : vertices("lid_margins"))
    if (side_of(v) == 0) {
      edge_lo = glm::min(edge_lo, pixel_of(model().rest_positions[v]));
      edge_hi = glm::max(edge_hi, pixel_of(model().rest_positions[v]));
    }
  const Image open = picture(1.0);
  int lash_pixels = 0;
  const float third = (edge_hi.x - edge_lo.x) / 3.0f;
  for (int y = int(edge_lo.y) - 12; y <= int(edge_hi.y); ++y)
    for (int x = int(edge_lo.x + third); x <= int(edge_hi.x - third); ++x)
      lash_pixels += luminance(open.pixel(x, y)) < dark_below;
  EXPECT_GT(lash_pixels, 20) << "no lashes over the open eye";
}

// The pieces of a surface that share no point: by union-find over its triangles' corners.
std::vector<std::vector<uint32_t>> pieces_of(const char* surface) {
  const Surface& s = model().surfaces[size_t(model().find_surface(surface))];
  std::vector<uint32_t> parent(model().vertex_count());
  std::iota(parent.begin(), parent.end(), 0u);
  auto root = [&](uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (uint32_t i = s.first_index; i < s.first_index + s.index_count; i += 3)
    for (int k = 1; k < 3; ++k) parent[root(model().indices[i + uint32_t(k)])] = root(model().indices[i]);
  std::map<uint32_t, std::vector<uint32_t>> by_root;
  for (uint32_t v = s.first_vertex; v < s.first_vertex + s.vertex_count; ++v) by_root[root(v)].push_back(v);
  std::vector<std::vector<uint32_t>> out;
  for (auto& [r, vs] : by_root) out.push_back(std::move(vs));
  return out;
}

// Teeth are teeth: each a piece of its own, as wide as an adult's (0.5 to 1.1 cm along the
// arch), with gums over the roots; in a close-up of f/v the upper teeth read as a row of teeth,
// bright crowns with dark gaps between them, not one white strip.
TEST(CloseUp, TeethAreSeparateTeethWithGums) {
  for (const char* row : {"upper_teeth", "lower_teeth"}) {
    const auto pieces = pieces_of(row);
    EXPECT_EQ(pieces.size(), 12u) << row << ": six teeth a side";
    for (const auto& piece : pieces) {
      float lo = INFINITY, hi = -INFINITY;
      for (uint32_t v : piece) {
        lo = std::min(lo, model().rest_positions[v].x);
        hi = std::max(hi, model().rest_positions[v].x);
      }
      // Along x for the front teeth; the side teeth run back along the arch, so their x extent
      // is smaller than their width.
      EXPECT_LT(hi - lo, 1.1f) << row;
      EXPECT_GT(hi - lo, 0.2f) << row;
    }
  }
  const auto gums = vertices("gums");
  ASSERT_GT(gums.size(), 100u);
  float upper_root = -INFINITY, lower_root = INFINITY;
  for (uint32_t v : vertices("upper_teeth")) upper_root = std::max(upper_root, model().rest_positions[v].y);
  for (uint32_t v : vertices("lower_teeth")) lower_root = std::min(lower_root, model().rest_positions[v].y);
  int over_upper = 0, under_lower = 0;
  for (uint32_t v : gums) {
    over_upper += model().rest_positions[v].y > upper_root;
    under_lower += model().rest_positions[v].y < lower_root;
  }
  EXPECT_GT(over_upper, 30) << "gums over the upper roots";
  EXPECT_GT(under_lower, 30) << "gums under the lower roots";

  auto renderer = Renderer::create(test::default_model());
  ASSERT_TRUE(renderer.ok()) << renderer.error().message;
  Scene scene = default_scene(model());
  scene.mode = RenderMode::textured;
  scene.camera.framing = Framing::face;
  const auto lipsync = LipSync::shared(model());
  ASSERT_TRUE(lipsync);
  const Expression* ff = lipsync->visemes().find("FF");
  ASSERT_NE(ff, nullptr);
  constexpr int kSize = 512;
  auto image = (*renderer)->render_parameters(ff->values, scene, kSize, kSize);
  ASSERT_TRUE(image.ok());
  // The row through the middle of the upper front teeth's crowns, on the picture.
  const auto mesh = deform(model(), ff->values);
  ASSERT_TRUE(mesh.ok());
  const glm::mat4 camera = (*renderer)->view_projection(kSize, kSize, scene.camera);
  float edge = -INFINITY, x_lo = INFINITY, x_hi = -INFINITY;
  for (uint32_t v : vertices("upper_teeth")) {
    const vec3 p = mesh->positions[v];
    if (std::abs(p.x) > 1.6f) continue;  // the six front teeth
    const glm::vec4 clip = camera * glm::vec4(p, 1.0f);
    const glm::vec2 at((clip.x / clip.w * 0.5f + 0.5f) * kSize, (0.5f - clip.y / clip.w * 0.5f) * kSize);
    edge = std::max(edge, at.y);  // the biting edge is the lowest on the picture
    x_lo = std::min(x_lo, at.x);
    x_hi = std::max(x_hi, at.x);
  }
  const int y = int(edge) - 3;
  int runs = 0;
  bool bright = false;
  for (int x = int(x_lo); x <= int(x_hi); ++x) {
    const uint8_t* p = image->pixel(x, y);
    const bool now = p[0] > 190 && p[1] > 180 && p[2] > 160;
    runs += now && !bright;
    bright = now;
  }
  EXPECT_GE(runs, 5) << "the upper front teeth as separate crowns along row " << y;
}

// Ambient occlusion is baked into the asset (glTF COLOR_0, which multiplies the base colour):
// dark in the mouth's pouch and the eye sockets, darker under the nose and under the chin; the
// forehead and the cheeks, open to the sky, stay light. (Shading.BakedOcclusion… renders it.)
TEST(CloseUp, OcclusionIsBakedWhereLightCannotReach) {
  const auto& sky = model().vertex_colors;
  ASSERT_EQ(sky.size(), model().vertex_count());
  auto mean = [&](const std::vector<uint32_t>& vs) {
    float sum = 0;
    for (uint32_t v : vs) sum += sky[v].g;
    return vs.empty() ? NAN : sum / float(vs.size());
  };
  auto where = [&](const char* surface, auto keep) {
    std::vector<uint32_t> out;
    for (uint32_t v : vertices(surface))
      if (keep(model().rest_positions[v])) out.push_back(v);
    return out;
  };
  for (const glm::vec3& c : sky) {
    EXPECT_EQ(c.r, c.g);
    EXPECT_EQ(c.g, c.b);
    EXPECT_GE(c.g, 0.0f);
    EXPECT_LE(c.g, 1.0f);
  }
  float tip_y = 0, tip_z = -INFINITY, menton = INFINITY;
  for (uint32_t v : vertices("skin")) {
    const vec3 p = model().rest_positions[v];
    if (p.z > tip_z) tip_z = p.z, tip_y = p.y;
    if (std::abs(p.x) < 0.5f) menton = std::min(menton, p.y);
  }
  const float forehead = mean(where("skin", [&](vec3 p) { return p.y > tip_y + 5.5f && std::abs(p.x) < 3.0f; }));
  const float cheeks = mean(where("skin", [&](vec3 p) {
    return std::abs(p.x) > 3.5f && std::abs(p.x) < 5.0f && p.y < tip_y && p.y > tip_y - 2.5f;
  }));
  const float under_nose = mean(where("skin", [&](vec3 p) {
    return std::abs(p.x) < 1.2f && p.y < tip_y - 0.6f && p.y > tip_y - 1.6f && p.z > tip_z - 2.2f;
  }));
  const float under_chin = mean(where("head", [&](vec3 p) {
    return std::abs(p.x) < 3.0f && p.y < menton - 0.3f && p.y > menton - 2.5f && p.z > 0.0f;
  }));
  EXPECT_GT(forehead, 0.9f);
  EXPECT_LT(mean(vertices("mouth_cavity")), 0.55f);
  EXPECT_LT(mean(vertices("eye_sockets")), forehead - 0.2f);
  EXPECT_LT(under_nose, forehead - 0.05f);
  EXPECT_LT(under_chin, cheeks - 0.05f);
}

// The upper lid has a crease (the supratarsal fold) above it: straight up from the middle of each
// eye's opening, the skin's texture darkens in a band a few millimetres above the lid's edge and
// is lighter again both below it, on the lid, and above it, under the brow.
TEST(CloseUp, EachUpperLidHasACreaseAboveIt) {
  auto texture = read_image(test::data_dir() / "skin.png");
  ASSERT_TRUE(texture.ok()) << texture.error().message;
  const std::vector<uint32_t> skin = vertices("skin"), sockets = vertices("eye_sockets");
  for (int side = 0; side < 2; ++side) {
    SCOPED_TRACE(side == 0 ? "right eye" : "left eye");
    const vec3 centre = eye_centre(side);
    // The opening's top at the eye's middle: the highest point of the socket's rim near it.
    vec3 top(0, -INFINITY, 0);
    for (uint32_t v : sockets) {
      const vec3 p = model().rest_positions[v];
      if (std::abs(p.x - centre.x) < 0.35f && p.y > top.y) top = p;
    }
    ASSERT_GT(top.y, centre.y);
    // The skin point there, and the skin point nearest straight above it, for the texture's scale.
    const uint32_t* at = nullptr;
    const uint32_t* above = nullptr;
    for (const uint32_t& v : skin) {
      const vec3 p = model().rest_positions[v];
      if (glm::distance(p, top) < 1e-3f) at = &v;
      if (std::abs(p.x - top.x) < 0.4f && p.y > top.y + 0.5f && p.y < top.y + 1.5f &&
          (!above || p.y < model().rest_positions[*above].y))
        above = &v;
    }
    ASSERT_TRUE(at && above);
    const glm::vec2 uv0 = model().uvs[*at], uv1 = model().uvs[*above];
    const float per_cm = (uv0.y - uv1.y) / (model().rest_positions[*above].y - top.y);  // v falls as y rises
    ASSERT_GT(per_cm, 0.0f);
    auto luminance_at = [&](float cm) {  // straight up the texture from the opening's top
      const int x = int(uv0.x * float(texture->width)), y = int((uv0.y - cm * per_cm) * float(texture->height));
      const uint8_t* px = texture->pixel(std::clamp(x, 0, texture->width - 1), std::clamp(y, 0, texture->height - 1));
      return 0.3f * px[0] + 0.59f * px[1] + 0.11f * px[2];
    };
    float darkest = INFINITY, where = 0;
    for (float cm = 0.15f; cm <= 1.0f; cm += 0.02f)
      if (luminance_at(cm) < darkest) darkest = luminance_at(cm), where = cm;
    EXPECT_GT(where, 0.25f) << "the crease is above the lid's edge";
    EXPECT_LT(where, 0.9f) << "and below the brow";
    EXPECT_LT(darkest, 0.9f * luminance_at(0.1f)) << "darker than the lid below it";
    EXPECT_LT(darkest, 0.9f * luminance_at(1.3f)) << "and than the skin above it";
  }
}

}  // namespace
}  // namespace mien
