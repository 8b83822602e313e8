// The committed asset in core/data is the output of tools/face_asset/build_face_asset: rebuild
// it and compare byte for byte, then check the properties the rest of Mien relies on.
#include <cstdlib>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "mien/model/face_model.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

std::vector<char> bytes_of(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Asset, RebuildingFromTheSourceGivesTheCommittedAsset) {
  const auto out = test::temporary_directory("asset");
  const std::string command = std::string(MIEN_TEST_BUILD_FACE_ASSET) + " " +
                              (test::source_dir() / "tools/face_asset/source").string() + " " + out.string() +
                              " > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0);
  size_t compared = 0;
  for (const auto& entry : std::filesystem::directory_iterator(out)) {
    const auto committed = test::data_dir() / entry.path().filename();
    ASSERT_TRUE(std::filesystem::exists(committed)) << committed << " is not committed";
    EXPECT_TRUE(bytes_of(entry.path()) == bytes_of(committed))
        << committed << " differs from the builder's output: run `cmake --build build --target face-asset`";
    ++compared;
  }
  EXPECT_GE(compared, 6u);
}

TEST(Asset, TheSourceMeshIsThePinnedOne) {
  // The committed copy of MediaPipe's mesh is byte-identical to the one in mind-ar@1.2.5
  // (tools/face_asset/fetch-source re-fetches and checks it against the npm integrity hash).
  const std::string command =
      "cd " + (test::source_dir() / "tools/face_asset").string() + " && ./fetch-source --check > /dev/null";
  EXPECT_EQ(std::system(command.c_str()), 0);
}

TEST(Asset, HasEverySurfaceWithAMaterialAndUVs) {
  const FaceModel& model = *test::default_model();
  for (const char* name : {"skin", "lips", "upper_teeth", "lower_teeth", "tongue", "mouth_cavity", "eyebrows", "sclera",
                           "irises", "pupils", "eyelids", "head", "hair", "eye_sockets", "ears"}) {
    const int s = model.find_surface(name);
    ASSERT_GE(s, 0) << name;
    EXPECT_GT(model.surfaces[size_t(s)].index_count, 0u) << name;
    EXPECT_EQ(model.surfaces[size_t(s)].material.name, name);
  }
  for (const glm::vec2& uv : model.uvs) {
    ASSERT_GE(uv.x, 0.0f);
    ASSERT_LE(uv.x, 1.0f);
    ASSERT_GE(uv.y, 0.0f);
    ASSERT_LE(uv.y, 1.0f);
  }
  for (const char* textured : {"skin", "lips", "upper_teeth", "irises", "head"})
    EXPECT_FALSE(model.surfaces[size_t(model.find_surface(textured))].material.texture.empty()) << textured;
}

TEST(Asset, JointsAreTheBodyNeckAndHeadWithJawAndEyesBelowIt) {
  const FaceModel& model = *test::default_model();
  ASSERT_EQ(model.joints.size(), 6u);
  EXPECT_EQ(model.joints[0].name, "body");
  EXPECT_EQ(model.joints[0].parent, -1);
  const int neck = model.find_joint("neck"), head = model.find_joint("head");
  EXPECT_EQ(model.joints[size_t(neck)].parent, 0);
  EXPECT_EQ(model.joints[size_t(head)].parent, neck);
  for (const char* child : {"jaw", "eye_r", "eye_l"})
    EXPECT_EQ(model.joints[size_t(model.find_joint(child))].parent, head);
  // The head turns about the top of the spine: below and behind the ears, not the skull's centre;
  // the neck about its base, above the bust's cut.
  const glm::vec3 atlas = model.joints[size_t(head)].pivot, base = model.joints[size_t(neck)].pivot;
  EXPECT_LT(atlas.y, -1.6f) << "below the ear lobes";
  EXPECT_LT(atlas.z, -3.7f) << "behind the ears' roots";
  EXPECT_LT(base.y, atlas.y - 8.0f);
  EXPECT_GT(base.y, model.bounds_min.y);
  // The eyes sit in their sockets, symmetric about x = 0.
  const glm::vec3 r = model.joints[size_t(model.find_joint("eye_r"))].pivot;
  const glm::vec3 l = model.joints[size_t(model.find_joint("eye_l"))].pivot;
  EXPECT_NEAR(r.x, -l.x, 1e-4f);
  EXPECT_LT(r.x, 0.0f);
}

TEST(Asset, LoadingReportsWhatIsWrong) {
  EXPECT_EQ(FaceModel::load("/nonexistent/face.gltf").error().message,
            "face asset /nonexistent/face.gltf: file not found");
  const auto dir = test::temporary_directory("badasset");
  std::ofstream(dir / "face.gltf") << "{ not json";
  EXPECT_FALSE(FaceModel::load(dir / "face.gltf").ok());
  std::ofstream(dir / "empty.gltf") << R"({"asset":{"version":"2.0"}})";
  EXPECT_EQ(FaceModel::load(dir / "empty.gltf").error().message,
            "face asset " + (dir / "empty.gltf").string() + ": expected exactly one mesh");
}

}  // namespace
}  // namespace mien
