// glTF out over HTTP: GET …/export.glb and the export job's "glb" format give the same file, a
// glb three.js and the validator accept (tests/e2e/interchange.test.mjs plays it); bad ranges and
// render-only fields get 422s that name them.
#include <tiny_gltf.h>

#include <fstream>
#include <sstream>

#include "api/api_support.hpp"

namespace mien {
namespace {

std::string every_kind() {
  std::ifstream in(std::filesystem::path(MIEN_TEST_SOURCE_DIR) / "tests/data/gltf/every-kind.json");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

tinygltf::Model read_glb(const std::string& bytes) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model gltf;
  std::string error, warning;
  loader.SetImageLoader([](tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                           void*) { return true; },
                        nullptr);
  EXPECT_TRUE(loader.LoadBinaryFromMemory(&gltf, &error, &warning, reinterpret_cast<const unsigned char*>(bytes.data()),
                                          unsigned(bytes.size())))
      << error;
  return gltf;
}

TEST_F(Api, ExportGlbAndTheGlbJobGiveTheSessionsHeadAndAnimation) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto put = c.Put(base + "/animation", s.auth(), every_kind(), "application/json");
  ASSERT_EQ(put->status, 200) << put->body;

  auto got = c.Get(base + "/export.glb", s.auth());
  ASSERT_EQ(got->status, 200) << got->body;
  EXPECT_EQ(got->get_header_value("Content-Type"), "model/gltf-binary");
  EXPECT_NE(got->get_header_value("Content-Disposition").find(s.id + ".glb"), std::string::npos);
  ASSERT_GT(got->body.size(), 12u);
  EXPECT_EQ(got->body.substr(0, 4), "glTF");
  const tinygltf::Model gltf = read_glb(got->body);
  ASSERT_EQ(gltf.animations.size(), 1u);
  EXPECT_EQ(gltf.animations[0].channels.size(), 5u);  // the weights and four joints
  ASSERT_EQ(gltf.meshes.size(), 1u);
  ASSERT_EQ(gltf.images.size(), 4u);  // the textures, embedded
  for (const tinygltf::Image& image : gltf.images) EXPECT_GE(image.bufferView, 0);

  // The job writes the same file.
  auto started = c.Post(base + "/exports", s.auth(), R"({"format":"glb"})", "application/json");
  ASSERT_EQ(started->status, 202) << started->body;
  const json done = wait_for_job(c, s, body_of(started)["id"]);
  ASSERT_EQ(done["state"], "done") << done.dump();
  auto result = c.Get("/api/v1/jobs/" + done["id"].get<std::string>() + "/result", s.auth());
  ASSERT_EQ(result->status, 200);
  EXPECT_EQ(result->get_header_value("Content-Type"), "model/gltf-binary");
  EXPECT_NE(result->get_header_value("Content-Disposition").find("animation.glb"), std::string::npos);
  EXPECT_EQ(result->body, got->body);

  // A range: time 0 is frame 10.
  auto range = c.Get(base + "/export.glb?from=10&to=20", s.auth());
  ASSERT_EQ(range->status, 200) << range->body;
  const tinygltf::Model part = read_glb(range->body);
  ASSERT_EQ(part.animations.size(), 1u);
  const tinygltf::Accessor& times = part.accessors[size_t(part.animations[0].samplers[0].input)];
  EXPECT_EQ(times.minValues.at(0), 0.0);
  EXPECT_NEAR(times.maxValues.at(0), 10.0 / 25.0, 1e-6);

  // Without a token, 401; a still session exports its pose without an animation.
  EXPECT_EQ(c.Get(base + "/export.glb")->status, 401);
  const Created still = create(c);
  auto pose = c.Get("/api/v1/sessions/" + still.id + "/export.glb", still.auth());
  ASSERT_EQ(pose->status, 200);
  EXPECT_TRUE(read_glb(pose->body).animations.empty());
}

TEST_F(Api, BadGlbRangesAndRenderFieldsAre422WithTheirPointers) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto pointer_of = [](const httplib::Result& r) {
    const json body = body_of(r);
    return body.contains("errors") && !body["errors"].empty() ? body["errors"][0].value("pointer", "") : "";
  };
  auto backwards = c.Get(base + "/export.glb?from=20&to=5", s.auth());
  EXPECT_EQ(backwards->status, 422);
  EXPECT_EQ(pointer_of(backwards), "/to");
  auto word = c.Get(base + "/export.glb?from=soon", s.auth());
  EXPECT_EQ(word->status, 422);
  EXPECT_EQ(pointer_of(word), "/from");
  auto sized = c.Post(base + "/exports", s.auth(), R"({"format":"glb","width":256})", "application/json");
  EXPECT_EQ(sized->status, 422);
  EXPECT_EQ(pointer_of(sized), "/width");
  EXPECT_NE(sized->body.find("glb"), std::string::npos) << sized->body;
  auto long_one = c.Post(base + "/exports", s.auth(), R"({"format":"glb","to":900000})", "application/json");
  EXPECT_EQ(long_one->status, 422);
  EXPECT_EQ(pointer_of(long_one), "/to");
}

}  // namespace
}  // namespace mien
