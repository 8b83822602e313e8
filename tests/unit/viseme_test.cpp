// The visemes (core/data/visemes.json) as mouths: each distinct, none crossing the lips, showing
// teeth through closed lips or pushing the tongue through anything.
#include <cmath>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "mien/model/deform.hpp"
#include "mien/model/parameters.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using glm::vec3;
using test::model;  // (test_support.hpp)
const ExpressionLibrary& visemes() {
  return test::default_visemes();
}

DeformedMesh deformed(const ParameterValues& values) {
  auto mesh = deform(model(), values);
  EXPECT_TRUE(mesh.ok());
  return std::move(mesh).value();
}
DeformedMesh viseme_mesh(const std::string& name) {
  const Expression* v = visemes().find(name);
  EXPECT_NE(v, nullptr) << name;
  return deformed(v->values);
}

// Which surfaces rays from in front of the mouth meet first, looking from `yaw` degrees around.
std::map<std::string, int> mouth_hits(const DeformedMesh& mesh, float yaw_degrees) {
  const glm::mat4 turn = glm::rotate(glm::mat4(1.0f), glm::radians(yaw_degrees), vec3(0, 1, 0));
  const vec3 direction = vec3(turn * glm::vec4(0, 0, -1, 0));
  std::map<std::string, int> hits;
  for (float x = -2.6f; x <= 2.6f; x += 0.1f)
    for (float y = -5.5f; y <= -3.0f; y += 0.05f) {
      const vec3 target(x, y, 5.0f);
      ++hits[test::first_hit_surface(model(), mesh.positions, target - 30.0f * direction, direction)];
    }
  return hits;
}

int inside_hits(std::map<std::string, int> hits) {
  return hits["upper_teeth"] + hits["lower_teeth"] + hits["tongue"] + hits["mouth_cavity"];
}

TEST(Visemes, AreTheFifteenOfTheOculusSetInItsOrder) {
  const char* expected[] = {"sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou"};
  ASSERT_EQ(visemes().expressions().size(), std::size(expected));
  for (size_t i = 0; i < std::size(expected); ++i) EXPECT_EQ(visemes().expressions()[i].name, expected[i]);
  EXPECT_EQ(visemes().neutral().values, default_parameters(model())) << "sil is the rest mouth";
}

TEST(Visemes, MoveOnlyTheMouthAndLeaveTheExpressionParametersAlone) {
  const ParameterValues rest = default_parameters(model());
  for (const Expression& v : visemes().expressions())
    for (size_t p = 0; p < rest.size(); ++p) {
      const Parameter& parameter = model().parameters[p];
      if (parameter.group != "mouth" || parameter.name == "smile" || parameter.name == "upperlip") {
        EXPECT_EQ(v.values[p], rest[p]) << v.name << " sets " << parameter.name;
      }
    }
}

TEST(Visemes, AreEachADistinctMouth) {
  const auto mouth = [] {
    std::vector<uint32_t> ids;
    for (const char* s : {"lips", "tongue", "lower_teeth"})
      for (uint32_t v : test::surface_vertices(model(), s)) ids.push_back(v);
    return ids;
  }();
  std::vector<DeformedMesh> meshes;
  for (const Expression& v : visemes().expressions()) meshes.push_back(deformed(v.values));
  for (size_t a = 0; a < meshes.size(); ++a)
    for (size_t b = a + 1; b < meshes.size(); ++b) {
      float largest = 0;
      for (uint32_t v : mouth)
        largest = std::max(largest, glm::distance(meshes[a].positions[v], meshes[b].positions[v]));
      EXPECT_GT(largest, 0.2f) << visemes().expressions()[a].name << " and " << visemes().expressions()[b].name
                               << " are the same mouth";
    }
}

TEST(Visemes, NeverCrossTheLipsOrPushTeethOrTongueThroughAnything) {
  for (const Expression& v : visemes().expressions()) {
    const DeformedMesh mesh = deformed(v.values);
    EXPECT_EQ(test::surface_crossings(model(), mesh.positions, "lips", "lips"), 0) << v.name << ": the lips cross";
    for (const char* into : {"lips", "skin"}) {
      EXPECT_EQ(test::surface_crossings(model(), mesh.positions, "upper_teeth", into), 0) << v.name << " " << into;
      EXPECT_EQ(test::surface_crossings(model(), mesh.positions, "lower_teeth", into), 0) << v.name << " " << into;
    }
    for (const char* into : {"upper_teeth", "lower_teeth", "lips", "skin", "mouth_cavity"})
      EXPECT_EQ(test::surface_crossings(model(), mesh.positions, "tongue", into), 0)
          << v.name << ": the tongue pierces the " << into;
  }
}

// A rounded mouth (o, u, w and everything between them and a spread or open one) shows no tooth
// or gum through its lips: the white specks a viewer saw between rounded lips were the old teeth
// strip's points poking through them.
TEST(Visemes, ARoundedMouthShowsNoToothOrGumThroughTheLips) {
  for (double round : {0.5, 1.0})
    for (double jaw : {0.0, 2.0, 5.0, 10.0})
      for (double width : {-1.0, 0.0})
        for (double press : {0.0, 0.5}) {
          const DeformedMesh mesh = deformed(
              test::with(model(), {{"lipround", round}, {"jawangle", jaw}, {"lipwidth", width}, {"lippress", press}}));
          for (const char* piercing : {"upper_teeth", "lower_teeth", "gums"})
            for (const char* into : {"lips", "skin"})
              EXPECT_EQ(test::surface_crossings(model(), mesh.positions, piercing, into), 0)
                  << piercing << " through the " << into << " at lipround " << round << ", jawangle " << jaw
                  << ", lipwidth " << width << ", lippress " << press;
        }
}

TEST(Visemes, ClosedLipsHideTheTeethFromTheFrontAndTheSide) {
  for (const char* name : {"sil", "PP"}) {
    const DeformedMesh mesh = viseme_mesh(name);
    for (float yaw : {0.0f, 35.0f, -35.0f}) {
      const auto hits = mouth_hits(mesh, yaw);
      EXPECT_EQ(inside_hits(hits), 0) << name << " at " << yaw << "°: teeth, tongue or cavity show";
      EXPECT_GT(hits.at("lips"), 100) << name;
    }
  }
}

TEST(Visemes, ShapeTheMouthTheWayTheirSoundsNeed) {
  const DeformedMesh rest = viseme_mesh("sil");
  const auto lips = test::surface_vertices(model(), "lips");
  auto lip_front = [&](const DeformedMesh& m) {
    float z = -INFINITY;
    for (uint32_t v : lips) z = std::max(z, m.positions[v].z);
    return z;
  };
  auto mouth_width = [&](const DeformedMesh& m) {
    float lo = INFINITY, hi = -INFINITY;
    for (uint32_t v : lips) lo = std::min(lo, m.positions[v].x), hi = std::max(hi, m.positions[v].x);
    return hi - lo;
  };
  // PP presses the lips: thinner than at rest, still shut (above).
  const DeformedMesh pp = viseme_mesh("PP");
  auto lip_height = [&](const DeformedMesh& m) {
    float lo = INFINITY, hi = -INFINITY;
    for (uint32_t v : lips)
      if (std::abs(m.positions[v].x) < 0.3f) lo = std::min(lo, m.positions[v].y), hi = std::max(hi, m.positions[v].y);
    return hi - lo;
  };
  EXPECT_LT(lip_height(pp), 0.8f * lip_height(rest));
  // ou and oh round and push the lips out; E and ih spread them.
  for (const char* name : {"ou", "oh"}) {
    const DeformedMesh m = viseme_mesh(name);
    EXPECT_GT(lip_front(m), lip_front(rest) + 0.3f) << name;
    EXPECT_LT(mouth_width(m), 0.85f * mouth_width(rest)) << name;
  }
  for (const char* name : {"E", "ih"}) EXPECT_GT(mouth_width(viseme_mesh(name)), 1.08f * mouth_width(rest)) << name;
  // aa opens wide: the inside of the mouth shows from the front.
  EXPECT_GT(inside_hits(mouth_hits(viseme_mesh("aa"), 0.0f)), 400);
  // FF: the lower lip meets the upper teeth's biting edge, in front of them.
  const DeformedMesh ff = viseme_mesh("FF");
  float nearest = INFINITY;
  for (uint32_t t : test::surface_vertices(model(), "upper_teeth"))
    for (uint32_t v : lips)
      if (ff.positions[v].y < ff.positions[t].y && std::abs(ff.positions[v].x) < 1.0f)
        nearest = std::min(nearest, glm::distance(ff.positions[v], ff.positions[t]));
  EXPECT_LT(nearest, 0.2f) << "FF: the lower lip does not reach the upper teeth";
  EXPECT_GT(mouth_hits(ff, 0.0f)["upper_teeth"], 20) << "FF: the upper teeth do not show on the lip";
  // TH: the tongue tip shows between the teeth, in front of the lower incisors.
  const DeformedMesh th = viseme_mesh("TH");
  const auto th_hits = mouth_hits(th, 0.0f);
  EXPECT_GT(th_hits.count("tongue") ? th_hits.at("tongue") : 0, 10) << "TH: no tongue between the teeth";
  float tongue_front = -INFINITY, incisor_front = -INFINITY;
  for (uint32_t v : test::surface_vertices(model(), "tongue")) tongue_front = std::max(tongue_front, th.positions[v].z);
  for (uint32_t v : test::surface_vertices(model(), "lower_teeth"))
    incisor_front = std::max(incisor_front, th.positions[v].z);
  EXPECT_GT(tongue_front, incisor_front) << "TH: the tongue stays behind the teeth";
  // DD: the tongue tip rises behind the upper teeth.
  const DeformedMesh dd = viseme_mesh("DD"), kk = viseme_mesh("kk");
  float dd_top = -INFINITY, kk_top = -INFINITY;
  for (uint32_t v : test::surface_vertices(model(), "tongue"))
    dd_top = std::max(dd_top, dd.positions[v].y), kk_top = std::max(kk_top, kk.positions[v].y);
  EXPECT_GT(dd_top, kk_top + 0.5f) << "DD: the tongue tip is not raised";
}

}  // namespace
}  // namespace mien
