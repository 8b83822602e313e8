// Key frames, the animation file, and the meshes, clips and curves sampled from them.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <csignal>
#include <fstream>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "api/api_support.hpp"
#include "mien/media/image.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/parameters.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using nlohmann::json;

// A key's tangent handle, as the editor's curve panel sets it: PUT with `tangents` shapes the
// curve, /curves reports the slope at each key, a PUT that leaves them out keeps them, a bad one
// is named at its pointer, and undo takes it back.
TEST_F(Api, TangentsSetAtKeysShapeTheCurveAndUndo) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  ASSERT_EQ(c.Patch(base + "/animation", s.auth(), R"({"interpolation":"cardinal"})", "application/json")->status, 200);
  for (const char* key : {R"({"frame":0,"parameters":{"jawangle":0}})", R"({"frame":10,"parameters":{"jawangle":10}})",
                          R"({"frame":20,"parameters":{"jawangle":0}})"})
    ASSERT_EQ(c.Post(base + "/keyframes", s.auth(), key, "application/json")->status, 201);
  const auto curves = [&] {
    return body_of(c.Get(base + "/curves?parameters=jawangle&from=0&to=20&step=1", s.auth()));
  };
  const json before = curves();
  ASSERT_EQ(before["tangents"]["jawangle"].size(), 3u);
  EXPECT_EQ(before["tangents"]["jawangle"][1], 0.0) << "a cardinal peak is flat";
  auto set = c.Put(base + "/keyframes/10", s.auth(), R"({"tangents":{"jawangle":1.5}})", "application/json");
  ASSERT_EQ(set->status, 200) << set->body;
  EXPECT_EQ(body_of(set)["keyframes"][1]["tangents"]["jawangle"], 1.5);
  EXPECT_EQ(body_of(set)["keyframes"][1]["parameters"]["jawangle"], 10) << "the key keeps its values";
  const json after = curves();
  EXPECT_EQ(after["tangents"]["jawangle"][1], 1.5);
  EXPECT_GT(after["curves"]["jawangle"][11].get<double>(), before["curves"]["jawangle"][11].get<double>());
  // Moving the key keeps its tangent; a tangent for what the key does not hold is named.
  auto moved = c.Put(base + "/keyframes/10", s.auth(), R"({"frame":12})", "application/json");
  ASSERT_EQ(moved->status, 200);
  EXPECT_EQ(body_of(moved)["keyframes"][1]["tangents"]["jawangle"], 1.5);
  auto bad = c.Put(base + "/keyframes/12", s.auth(), R"({"tangents":{"smile":1}})", "application/json");
  ASSERT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"][0]["pointer"], "/tangents/smile") << bad->body;
  // Linear has no tangents: none reported.
  ASSERT_EQ(c.Patch(base + "/animation", s.auth(), R"({"interpolation":"linear"})", "application/json")->status, 200);
  EXPECT_EQ(curves()["tangents"]["jawangle"], json::array());
  // Undo: linear again cardinal, then the move, then the tangent.
  for (int i = 0; i < 3; ++i) ASSERT_EQ(c.Post(base + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(curves()["tangents"]["jawangle"], before["tangents"]["jawangle"]);
}

TEST_F(Api, KeyFramesAndTheAnimationFile) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  c.Patch(base + "/parameters", s.auth(), R"({"jawangle": 10})", "application/json");
  auto first =
      c.Post(base + "/keyframes", s.auth(), R"({"frame": 0, "name": "start", "light": true})", "application/json");
  ASSERT_EQ(first->status, 201) << first->body;
  EXPECT_EQ(first->get_header_value("Location"), base + "/keyframes/0");
  // Parameters default to the current ones: all of them.
  EXPECT_EQ(body_of(first)["keyframes"][0]["parameters"]["jawangle"], 10);
  EXPECT_TRUE(body_of(first)["keyframes"][0].contains("light"));
  auto second =
      c.Post(base + "/keyframes", s.auth(), R"({"frame": 20.5, "parameters": {"jawangle": 0}})", "application/json");
  ASSERT_EQ(second->status, 201);
  EXPECT_EQ(second->get_header_value("Location"), base + "/keyframes/20.5");
  EXPECT_EQ(c.Get(base + "/keyframes", s.auth())->status, 200);
  ASSERT_EQ(c.Put(second->get_header_value("Location"), s.auth(), R"({"frame": 20})", "application/json")->status, 200);
  EXPECT_EQ(c.Post(base + "/keyframes", s.auth(), R"({"frame": 20})", "application/json")->status, 422);  // exists
  EXPECT_EQ(c.Post(base + "/keyframes", s.auth(), R"({"frame": -3})", "application/json")->status, 422);
  auto sampled = body_of(c.Get(base + "/parameters?frame=10", s.auth()));
  EXPECT_NEAR(sampled["parameters"]["jawangle"].get<double>(), 5.0, 1.5);
  EXPECT_EQ(sampled["light"]["position"], json::array({25, 30, 70}));  // the light key at 0 holds
  EXPECT_EQ(sampled["light"]["color"], json::array({1, 1, 1}));
  // PUT moves a key; DELETE removes one; unknown frames are 404.
  auto moved = c.Put(base + "/keyframes/20", s.auth(), R"({"frame": 30})", "application/json");
  ASSERT_EQ(moved->status, 200) << moved->body;
  EXPECT_EQ(body_of(moved)["keyframes"][1]["frame"], 30);
  EXPECT_EQ(body_of(moved)["keyframes"][1]["parameters"]["jawangle"], 0);
  EXPECT_EQ(c.Put(base + "/keyframes/99", s.auth(), R"({})", "application/json")->status, 404);
  EXPECT_EQ(c.Delete(base + "/keyframes/30", s.auth())->status, 200);
  EXPECT_EQ(c.Delete(base + "/keyframes/30", s.auth())->status, 404);
  // The animation file: GET saves, PUT loads (with every problem listed), PATCH changes settings.
  auto saved = c.Get(base + "/animation", s.auth());
  const json file = body_of(saved);
  EXPECT_EQ(file["format"], "mien-animation");
  EXPECT_EQ(file["keyframes"].size(), 1u);
  // What GET saves, PUT loads back as it is.
  EXPECT_EQ(c.Put(base + "/animation", s.auth(), saved->body, "application/json")->status, 200);
  auto bad =
      c.Put(base + "/animation", s.auth(),
            R"({"format":"mien-animation","version":1,"fps":0,"keyframes":[{"frame":1,"parameters":{"nose":1}}]})",
            "application/json");
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"].size(), 2u);
  EXPECT_EQ(body_of(bad)["errors"][0]["pointer"], "/fps");
  auto loaded = c.Put(
      base + "/animation", s.auth(),
      R"({"format":"mien-animation","version":1,"fps":30,"keyframes":[{"frame":0,"parameters":{"smile":1}},{"frame":10,"parameters":{"smile":0}}]})",
      "application/json");
  ASSERT_EQ(loaded->status, 200) << loaded->body;
  auto patched = c.Patch(base + "/animation", s.auth(),
                         R"({"interpolation":"linear","tracks":{"smile":{"tension":0.2}}})", "application/json");
  ASSERT_EQ(patched->status, 200) << patched->body;
  EXPECT_EQ(body_of(patched)["interpolation"], "linear");
  EXPECT_EQ(body_of(patched)["fps"], 30);
  EXPECT_EQ(c.Patch(base + "/animation", s.auth(), R"({"keyframes":[]})", "application/json")->status, 422);
  EXPECT_DOUBLE_EQ(body_of(c.Get(base + "/parameters?frame=5", s.auth()))["parameters"]["smile"].get<double>(), 0.5);
}

TEST_F(Api, MeshesClipsAndCurves) {
  const size_t vertices = test::default_model()->vertex_count();
  const json mesh = body_of(c.Get("/api/v1/model/mesh"));
  EXPECT_EQ(mesh["vertices"], vertices);
  EXPECT_EQ(mesh["positions"].size(), vertices * 3);
  EXPECT_EQ(mesh["uvs"].size(), vertices * 2);
  EXPECT_EQ(mesh["indices"].size(), test::default_model()->indices.size());
  std::string texture;
  for (const auto& surface : mesh["surfaces"])
    if (surface["name"] == "skin") texture = surface["material"]["texture"];
  auto png = c.Get(texture);
  ASSERT_EQ(png->status, 200) << texture;
  EXPECT_EQ(png->body.substr(1, 3), "PNG");
  EXPECT_EQ(c.Get("/api/v1/model/mesh?format=f32")->body.size(), vertices * 24);
  EXPECT_EQ(c.Get("/api/v1/model/mesh?format=xml")->status, 422);

  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  c.Put(
      base + "/animation", s.auth(),
      R"({"format":"mien-animation","version":1,"interpolation":"linear","keyframes":[{"frame":0,"parameters":{"jawangle":0}},{"frame":10,"parameters":{"jawangle":20}}]})",
      "application/json");
  auto one = c.Get(base + "/mesh?frame=5&format=f32", s.auth());
  ASSERT_EQ(one->status, 200);
  EXPECT_EQ(one->body.size(), vertices * 24);  // float32 positions then normals
  EXPECT_EQ(body_of(c.Get(base + "/mesh", s.auth()))["positions"].size(), vertices * 3);
  auto clip = c.Get(base + "/clip?from=0&to=10&step=2", s.auth());
  ASSERT_EQ(clip->status, 200);
  EXPECT_EQ(clip->get_header_value("X-Mien-Frame-Count"), "6");
  EXPECT_EQ(clip->body.size(), 6 * vertices * 24);
  EXPECT_EQ(c.Get(base + "/clip?from=0&to=1000000&step=0.01", s.auth())->status, 422);
  const json curves = body_of(c.Get(base + "/curves?parameters=jawangle,smile&from=0&to=10&step=5", s.auth()));
  EXPECT_EQ(curves["frames"], json::array({0, 5, 10}));
  EXPECT_EQ(curves["curves"]["jawangle"], json::array({0, 10, 20}));
  EXPECT_EQ(curves["keys"]["jawangle"], json::parse("[[0,0],[10,20]]"));
  EXPECT_EQ(curves["keys"]["smile"], json::array());
  EXPECT_EQ(c.Get(base + "/curves?parameters=nose", s.auth())->status, 422);
  // With the light: one position and colour per sampled frame (no light keys: the scene's).
  const json lit = body_of(c.Get(base + "/curves?parameters=jawangle&from=0&to=10&step=5&light=true", s.auth()));
  ASSERT_EQ(lit["light"]["position"].size(), 3u);
  EXPECT_EQ(lit["light"]["position"][2], json::array({25, 30, 70}));
  EXPECT_EQ(lit["light"]["color"][0], json::array({1, 1, 1}));
  EXPECT_FALSE(curves.contains("light"));
  EXPECT_EQ(c.Get(base + "/curves?parameters=jawangle&light=yes", s.auth())->status, 422);
}

// ?after=R waits for the next revision, so a client can send a change and fetch its mesh at once.
TEST_F(Api, MeshAfterARevisionWaitsForTheChange) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  const std::string rest = c.Get(base + "/mesh?format=f32", s.auth())->body;
  // Already newer: at once.
  auto now = c.Get(base + "/mesh?format=f32&after=0", s.auth());
  ASSERT_EQ(now->status, 200);
  EXPECT_EQ(now->get_header_value("ETag"), "\"r1\"");
  // Not yet: the answer waits for the PATCH sent a moment later, and shows it.
  std::thread patch([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    Client other = server->client();
    other.Patch(base + "/parameters", s.auth(), R"({"jawangle": 18})", "application/json");
  });
  const auto started = std::chrono::steady_clock::now();
  auto waited = c.Get(base + "/mesh?format=f32&after=1", s.auth());
  const auto took = std::chrono::steady_clock::now() - started;
  patch.join();
  ASSERT_EQ(waited->status, 200);
  EXPECT_EQ(waited->get_header_value("ETag"), "\"r2\"");
  EXPECT_NE(waited->body, rest);
  EXPECT_GE(took, std::chrono::milliseconds(250));
  EXPECT_LT(took, std::chrono::seconds(5));
  EXPECT_EQ(c.Get(base + "/mesh?after=-1", s.auth())->status, 422);
  EXPECT_EQ(c.Get(base + "/mesh?after=1.5", s.auth())->status, 422);
  // The token is still checked.
  EXPECT_EQ(c.Get(base + "/mesh?after=99")->status, 401);
}

// The single-frame mesh is cached per revision: every edit must still show in the next answer.
TEST_F(Api, SessionMeshFollowsEveryEdit) {
  const Created s = create(c);
  const std::string mesh = "/api/v1/sessions/" + s.id + "/mesh?format=f32";
  auto in_process = [](double jawangle) {
    const auto& model = *test::default_model();
    mien::ParameterValues values = mien::default_parameters(model);
    values[size_t(model.find_parameter("jawangle"))] = jawangle;
    const auto deformed = mien::deform(model, values);
    std::string bytes(reinterpret_cast<const char*>(deformed->positions.data()), deformed->positions.size() * 12);
    bytes.append(reinterpret_cast<const char*>(deformed->normals.data()), deformed->normals.size() * 12);
    return bytes;
  };
  const std::string rest = c.Get(mesh, s.auth())->body;
  EXPECT_EQ(rest, in_process(0));
  for (double jaw : {20.0, 7.5, 0.0}) {
    ASSERT_EQ(c.Patch("/api/v1/sessions/" + s.id + "/parameters", s.auth(), json{{"jawangle", jaw}}.dump(),
                      "application/json")
                  ->status,
              200);
    const std::string first = c.Get(mesh, s.auth())->body, again = c.Get(mesh, s.auth())->body;
    EXPECT_EQ(first, in_process(jaw)) << "jawangle " << jaw;
    EXPECT_EQ(again, first);
  }
  ASSERT_EQ(c.Post("/api/v1/sessions/" + s.id + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(c.Get(mesh, s.auth())->body, in_process(7.5));
}

}  // namespace
}  // namespace mien
