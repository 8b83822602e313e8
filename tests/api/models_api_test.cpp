// Your own avatar over HTTP: POST /models takes a .glb and answers with an id and a token;
// sessions on it draw, deform and export that avatar; its rig's mapping can be read, edited and
// reset; models survive a restart; bad files get the reader's reason. The avatars are made by
// tools/test_avatar (the default head rebuilt as a Ready Player Me style file).
#include <fstream>
#include <sstream>

#include "api/api_support.hpp"

namespace mien {
namespace {

const std::filesystem::path& avatars() {
  static const std::filesystem::path dir = [] {
    auto d = test::temporary_directory("api-avatars");
    for (const std::string flags : {"", "--tiny "}) {
      // Appended, not added: GCC 12 warns falsely on this `+` chain (its bug 105651).
      const std::string command = std::string(MIEN_TEST_MAKE_AVATAR).append(" ").append(flags).append(d.string());
      EXPECT_EQ(std::system(command.c_str()), 0) << command;
    }
    return d;
  }();
  return dir;
}

std::string file_bytes(const std::string& name) {
  std::ifstream in(avatars() / name, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

struct Model {
  std::string id, token;
  httplib::Headers auth() const { return {{"Authorization", "Bearer " + token}}; }
};

// `file`: a name in avatars(), or the bytes of a glb themselves.
Model upload(Client& c, const std::string& file, const std::string& name = "avatar") {
  const bool bytes = file.rfind("glTF", 0) == 0;
  auto r = c.Post("/api/v1/models?name=" + name, bytes ? file : file_bytes(file), "model/gltf-binary");
  EXPECT_TRUE(r);
  if (!r) return {};
  EXPECT_EQ(r->status, 201) << r->body;
  if (r->status != 201) return {};
  EXPECT_EQ(r->get_header_value("Location"), "/api/v1/models/" + body_of(r)["id"].get<std::string>());
  const json j = body_of(r);
  return {j["id"], j["token"]};
}

std::string f32_mesh(Client& c, const Created& s, const std::string& query = "") {
  auto r = c.Get("/api/v1/sessions/" + s.id + "/mesh?format=f32" + query, s.auth());
  EXPECT_EQ(r->status, 200) << r->body;
  return r->body;
}

TEST_F(Api, AnUploadedAvatarIsListedDescribedAndDeletedWithItsToken) {
  const Model m = upload(c, "avatar.glb", "my-avatar");
  ASSERT_FALSE(m.id.empty());

  const json list = body_of(c.Get("/api/v1/models"));
  ASSERT_EQ(list["models"].size(), 2u);
  EXPECT_EQ(list["models"][0]["id"], "default");
  EXPECT_TRUE(list["models"][0]["builtin"].get<bool>());
  const json& listed = list["models"][1];
  EXPECT_EQ(listed["id"], m.id);
  EXPECT_EQ(listed["name"], "my-avatar");
  EXPECT_EQ(listed["file_bytes"].get<size_t>(), file_bytes("avatar.glb").size());
  EXPECT_FALSE(listed.contains("token"));
  for (const char* p : {"jawangle", "smile", "eyelid", "xangle", "gazewidth"})
    EXPECT_NE(std::find(listed["driven_parameters"].begin(), listed["driven_parameters"].end(), p),
              listed["driven_parameters"].end())
        << p;

  const json detail = body_of(c.Get("/api/v1/models/" + m.id));
  EXPECT_EQ(detail["id"], m.id);
  bool has_smile = false;
  for (const json& t : detail["morph_targets"]) has_smile |= t["name"] == "mouthSmileLeft";
  EXPECT_TRUE(has_smile);

  // Its rest mesh names its own textures, which it serves.
  const json mesh = body_of(c.Get("/api/v1/models/" + m.id + "/mesh"));
  EXPECT_EQ(mesh["vertices"], listed["vertices"]);
  int textured = 0;
  for (const json& surface : mesh["surfaces"]) {
    if (surface["material"]["texture"].is_null()) continue;
    const std::string url = surface["material"]["texture"];
    EXPECT_EQ(url.rfind("/api/v1/models/" + m.id + "/textures/", 0), 0u) << url;
    auto texture = c.Get(url);
    ASSERT_EQ(texture->status, 200) << url;
    EXPECT_EQ(texture->get_header_value("Content-Type"), "image/png");
    EXPECT_EQ(texture->body.substr(1, 3), "PNG");
    ++textured;
  }
  EXPECT_GE(textured, 1);
  EXPECT_EQ(c.Get("/api/v1/models/" + m.id + "/textures/nothing.png")->status, 404);

  // Deleting takes the model's token; the built-in head stays.
  const std::string path = "/api/v1/models/" + m.id;
  EXPECT_EQ(c.Delete(path)->status, 401);
  EXPECT_EQ(c.Delete(path, httplib::Headers{{"Authorization", "Bearer nope"}})->status, 403);
  EXPECT_EQ(c.Delete("/api/v1/models/default", m.auth())->status, 409);
  EXPECT_EQ(c.Delete(path, m.auth())->status, 204);
  EXPECT_EQ(c.Get(path)->status, 404);
  EXPECT_EQ(c.Get(path + "/mesh")->status, 404);
  EXPECT_EQ(body_of(c.Get("/api/v1/models"))["models"].size(), 1u);
}

TEST_F(Api, ASessionOnAnAvatarDrawsDeformsAndExportsIt) {
  const Model m = upload(c, "avatar.glb");
  const json models = body_of(c.Get("/api/v1/models"));
  const size_t avatar_vertices = models["models"][1]["vertices"];
  // Another layout: Ready Player Me's meshes, not the built-in head's surfaces.
  const json head_surfaces = body_of(c.Get("/api/v1/model"))["surfaces"];
  const json avatar_surfaces = body_of(c.Get("/api/v1/models/" + m.id))["surfaces"];
  ASSERT_EQ(head_surfaces[0]["name"], "skin");
  ASSERT_EQ(avatar_surfaces[3]["name"], "Wolf3D_Head.0");

  const std::string smile = R"("parameters":{"smile":0.9,"jawangle":12})";
  const Created on_avatar = create(c, R"({"model":")" + m.id + "\"," + smile + "}");
  const Created on_head = create(c, "{" + smile + "}");
  const json state = body_of(c.Get("/api/v1/sessions/" + on_avatar.id, on_avatar.auth()));
  EXPECT_EQ(state["model"], m.id);
  EXPECT_EQ(body_of(c.Get("/api/v1/sessions/" + on_head.id, on_head.auth()))["model"], "default");
  // A textured avatar opens textured (in smooth mode its eyes were blank white), in its own skin
  // colour; the built-in head keeps smooth; a scene in the request still wins.
  EXPECT_EQ(state["scene"]["mode"], "textured");
  EXPECT_EQ(body_of(c.Get("/api/v1/sessions/" + on_head.id, on_head.auth()))["scene"]["mode"], "smooth");
  const Created asked = create(c, R"({"model":")" + m.id + R"(","scene":{"mode":"flat"}})");
  EXPECT_EQ(body_of(c.Get("/api/v1/sessions/" + asked.id, asked.auth()))["scene"]["mode"], "flat");
  EXPECT_EQ(c.Delete("/api/v1/sessions/" + asked.id, asked.auth())->status,
            204);  // (the sessions on it are counted below)

  // Its mesh is the avatar's, and the parameters move it.
  auto mesh = c.Get("/api/v1/sessions/" + on_avatar.id + "/mesh?format=f32", on_avatar.auth());
  ASSERT_EQ(mesh->status, 200);
  EXPECT_EQ(mesh->get_header_value("X-Mien-Vertex-Count"), std::to_string(avatar_vertices));
  EXPECT_EQ(mesh->body.size(), avatar_vertices * 24);
  const std::string rest = c.Get("/api/v1/models/" + m.id + "/mesh?format=f32")->body;
  EXPECT_TRUE(mesh->body != rest);

  // Frames in every mode; the avatar's differ from the built-in head's.
  for (const char* mode : {"wireframe", "flat", "smooth", "textured"}) {
    auto frame =
        c.Get("/api/v1/sessions/" + on_avatar.id + "/frame.png?width=128&height=128&mode=" + mode, on_avatar.auth());
    ASSERT_EQ(frame->status, 200) << mode << frame->body;
    auto head =
        c.Get("/api/v1/sessions/" + on_head.id + "/frame.png?width=128&height=128&mode=" + mode, on_head.auth());
    EXPECT_TRUE(frame->body != head->body) << mode;
  }

  // glb out carries the avatar's vertices; a GIF export renders it.
  auto glb = c.Get("/api/v1/sessions/" + on_avatar.id + "/export.glb", on_avatar.auth());
  ASSERT_EQ(glb->status, 200) << glb->body;
  auto head_glb = c.Get("/api/v1/sessions/" + on_head.id + "/export.glb", on_head.auth());
  EXPECT_NE(glb->body.size(), head_glb->body.size());
  const json key = {{"frame", 0}, {"parameters", {{"smile", 0}}}};
  ASSERT_EQ(c.Post("/api/v1/sessions/" + on_avatar.id + "/keyframes", on_avatar.auth(), key.dump(), "application/json")
                ->status,
            201);
  const json key2 = {{"frame", 4}, {"parameters", {{"smile", 1}}}};
  ASSERT_EQ(c.Post("/api/v1/sessions/" + on_avatar.id + "/keyframes", on_avatar.auth(), key2.dump(), "application/json")
                ->status,
            201);
  auto started = c.Post("/api/v1/sessions/" + on_avatar.id + "/exports", on_avatar.auth(),
                        R"({"format":"gif","width":64,"height":64})", "application/json");
  ASSERT_EQ(started->status, 202) << started->body;
  const json done = wait_for_job(c, on_avatar, body_of(started)["id"]);
  ASSERT_EQ(done["state"], "done") << done.dump();
  auto gif = c.Get("/api/v1/jobs/" + done["id"].get<std::string>() + "/result", on_avatar.auth());
  EXPECT_EQ(gif->body.substr(0, 6), "GIF89a");

  // A stateless render takes a model too.
  const json render = {{"model", m.id}, {"width", 64}, {"height", 64}};
  EXPECT_EQ(c.Post("/api/v1/render", render.dump(), "application/json")->status, 200);
  const json unknown = {{"model", "nope"}};
  auto bad = c.Post("/api/v1/render", unknown.dump(), "application/json");
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"][0]["pointer"], "/model");

  // The model stays while a session animates it.
  auto refused = c.Delete("/api/v1/models/" + m.id, m.auth());
  EXPECT_EQ(refused->status, 409);
  EXPECT_NE(body_of(refused)["detail"].get<std::string>().find("1 session"), std::string::npos);
  ASSERT_EQ(c.Delete("/api/v1/sessions/" + on_avatar.id, on_avatar.auth())->status, 204);
  EXPECT_EQ(c.Delete("/api/v1/models/" + m.id, m.auth())->status, 204);

  auto no_model = c.Post("/api/v1/sessions", R"({"model":"gone"})", "application/json");
  EXPECT_EQ(no_model->status, 422);
  EXPECT_EQ(body_of(no_model)["errors"][0]["pointer"], "/model");
}

// A T-posed avatar's arms hang relaxed: its description says which bones turned and how far, its
// glb stands relaxed unless ?rest_pose=file (or an export job's rest_pose) asks for the file's own,
// and rest_pose is refused where it means nothing.
TEST_F(Api, ATPosedAvatarStandsRelaxedAndExportsItsOwnRestOnlyWhenAsked) {
  const Model m = upload(c, "avatar-tpose.glb");
  const json described = body_of(c.Get("/api/v1/models/" + m.id));
  ASSERT_EQ(described["rest_pose"].size(), 2u) << described["rest_pose"];
  EXPECT_EQ(described["rest_pose"][0]["bone"], "LeftArm");
  EXPECT_NEAR(described["rest_pose"][0]["from_vertical"].get<double>(), 90.0, 0.5);
  EXPECT_EQ(described["rest_pose"][0]["to_vertical"], 12.0);
  EXPECT_EQ(body_of(c.Get("/api/v1/model"))["rest_pose"], json::array()) << "the built-in head is as it is";
  const Created s = create(c, R"({"model":")" + m.id + R"("})");
  const std::string base = "/api/v1/sessions/" + s.id;
  const auto relaxed = c.Get(base + "/export.glb", s.auth());
  const auto filed = c.Get(base + "/export.glb?rest_pose=file", s.auth());
  ASSERT_EQ(relaxed->status, 200);
  ASSERT_EQ(filed->status, 200);
  EXPECT_NE(relaxed->body, filed->body);
  EXPECT_EQ(c.Get(base + "/export.glb?rest_pose=relaxed", s.auth())->body, relaxed->body);
  EXPECT_EQ(c.Get(base + "/export.glb?rest_pose=t", s.auth())->status, 422);
  auto gif = c.Post(base + "/exports", s.auth(), R"({"format":"gif","rest_pose":"file"})", "application/json");
  ASSERT_EQ(gif->status, 422);
  EXPECT_EQ(body_of(gif)["errors"][0]["pointer"], "/rest_pose") << gif->body;
  auto job = c.Post(base + "/exports", s.auth(), R"({"format":"glb","rest_pose":"file"})", "application/json");
  ASSERT_EQ(job->status, 202) << job->body;
  const std::string id = body_of(job)["id"];
  std::string result;
  for (int i = 0; i < 200 && result.empty(); ++i) {
    const json state = body_of(c.Get("/api/v1/jobs/" + id, s.auth()));
    if (state["state"] == "done")
      result = c.Get("/api/v1/jobs/" + id + "/result", s.auth())->body;
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(result, filed->body) << "the job's glb is the file's rest too";
}

TEST_F(Api, AModelsMappingIsReadEditedAndReset) {
  const Model m = upload(c, "avatar.glb");
  const Created s = create(c, R"({"model":")" + m.id + R"(","parameters":{"smile":1}})");
  const Created neutral = create(c, R"({"model":")" + m.id + R"("})");
  const std::string mapping_path = "/api/v1/models/" + m.id + "/mapping";
  const json derived = body_of(c.Get(mapping_path));
  const json& smile = derived["parameters"]["smile"]["morphs"];
  ASSERT_GE(smile.size(), 2u);
  EXPECT_EQ(smile[0]["target"], "mouthSmileLeft");
  EXPECT_EQ(derived["parameters"]["xangle"]["bones"][0]["joint"], "neck");  // the turn is shared
  EXPECT_EQ(derived["parameters"]["xangle"]["bones"][1]["joint"], "head");
  // Its own viseme shapes, which speech moves (docs/interchange.md), are parameters of the table.
  EXPECT_EQ(derived["parameters"]["viseme_aa"]["morphs"][0]["target"], "viseme_aa");
  const std::string smiling = f32_mesh(c, s);

  // What GET gives, PUT takes back unchanged.
  auto same = c.Put(mapping_path, m.auth(), derived.dump(), "application/json");
  ASSERT_EQ(same->status, 200) << same->body;
  EXPECT_EQ(body_of(same), derived);
  EXPECT_TRUE(f32_mesh(c, s) == smiling);

  // Without smile's shapes the face is at rest where only smile moved it.
  json edited = derived;
  edited["parameters"]["smile"]["morphs"] = json::array();
  ASSERT_EQ(c.Put(mapping_path, m.auth(), edited.dump(), "application/json")->status, 200);
  const std::string unsmiling = f32_mesh(c, s);
  EXPECT_TRUE(unsmiling != smiling);
  EXPECT_TRUE(unsmiling == f32_mesh(c, neutral));
  EXPECT_TRUE(body_of(c.Get("/api/v1/models/" + m.id))["mapping_edited"].get<bool>());

  // Problems are named at their pointers and change nothing.
  const std::string wrong = R"({"parameters": {
      "smile": {"morphs": [{"target": "nope", "keys": [[1, 0], [0, 1]]}]},
      "bogus": {},
      "xangle": {"bones": [{"joint": "head", "axis": [0, 0, 0], "degrees_per_unit": 1}]}}})";
  auto refused = c.Put(mapping_path, m.auth(), wrong, "application/json");
  ASSERT_EQ(refused->status, 422) << refused->body;
  std::set<std::string> pointers;
  const json problem = body_of(refused);
  for (const json& e : problem["errors"]) pointers.insert(e["pointer"]);
  EXPECT_EQ(pointers, (std::set<std::string>{"/parameters/smile/morphs/0/target", "/parameters/smile/morphs/0/keys/1/0",
                                             "/parameters/bogus", "/parameters/xangle/bones/0/axis"}));
  EXPECT_TRUE(f32_mesh(c, s) == unsmiling);
  EXPECT_EQ(c.Put(mapping_path, edited.dump(), "application/json")->status, 401);
  EXPECT_EQ(c.Put("/api/v1/models/default/mapping", m.auth(), derived.dump(), "application/json")->status, 409);

  // DELETE goes back to the derived rig.
  auto reset = c.Delete(mapping_path, m.auth());
  ASSERT_EQ(reset->status, 200);
  EXPECT_EQ(body_of(reset), derived);
  EXPECT_TRUE(f32_mesh(c, s) == smiling);
}

TEST_F(Api, ModelsAndTheirMappingsSurviveARestart) {
  const Model m = upload(c, "avatar-meshopt.glb", "compressed");
  const Created s = create(c, R"({"model":")" + m.id + R"(","parameters":{"smile":1,"jawangle":8}})");
  json mapping = body_of(c.Get("/api/v1/models/" + m.id + "/mapping"));
  mapping["parameters"]["jawangle"]["morphs"][0]["keys"] = {{0, 0}, {4, 1}};
  ASSERT_EQ(c.Put("/api/v1/models/" + m.id + "/mapping", m.auth(), mapping.dump(), "application/json")->status, 200);
  const std::string before = f32_mesh(c, s);
  const std::string frame = c.Get("/api/v1/sessions/" + s.id + "/frame.png?width=96&height=96", s.auth())->body;

  server->stop(SIGKILL);
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  Client& again = *client_;
  const json listed = body_of(again.Get("/api/v1/models"));
  ASSERT_EQ(listed["models"].size(), 2u);
  EXPECT_EQ(listed["models"][1]["name"], "compressed");
  EXPECT_TRUE(listed["models"][1]["mapping_edited"].get<bool>());
  EXPECT_TRUE(f32_mesh(again, s) == before);
  EXPECT_TRUE(again.Get("/api/v1/sessions/" + s.id + "/frame.png?width=96&height=96", s.auth())->body == frame);
  // Its token still deletes it (once its session is gone).
  ASSERT_EQ(again.Delete("/api/v1/sessions/" + s.id, s.auth())->status, 204);
  EXPECT_EQ(again.Delete("/api/v1/models/" + m.id, m.auth())->status, 204);
}

TEST_F(Api, BadUploadsGetTheReaderReason) {
  // Not a glb, cut short, or nothing the rig knows: 422 with the reason.
  auto junk = c.Post("/api/v1/models", std::string("hello, world"), "model/gltf-binary");
  ASSERT_EQ(junk->status, 422);
  EXPECT_NE(body_of(junk)["detail"].get<std::string>().find("not a binary glTF"), std::string::npos) << junk->body;
  const std::string whole = file_bytes("avatar.glb");
  auto cut = c.Post("/api/v1/models", whole.substr(0, whole.size() / 2), "model/gltf-binary");
  EXPECT_EQ(cut->status, 422);
  auto nameless = c.Post("/api/v1/models", file_bytes("nameless.glb"), "model/gltf-binary");
  ASSERT_EQ(nameless->status, 422);
  const std::string detail = body_of(nameless)["detail"];
  EXPECT_NE(detail.find("looked for ARKit's 52 blendshape names"), std::string::npos) << detail;
  EXPECT_NE(detail.find("Key 1"), std::string::npos) << detail;
  EXPECT_NE(detail.find("Bone"), std::string::npos) << detail;

  // JSON is not a model; an empty body and a long name are named.
  EXPECT_EQ(c.Post("/api/v1/models", std::string("{}"), "application/json")->status, 415);
  EXPECT_EQ(body_of(c.Post("/api/v1/models", std::string(), "model/gltf-binary"))["errors"][0]["pointer"], "");
  auto long_name = c.Post("/api/v1/models?name=" + std::string(65, 'x'), file_bytes("tiny.glb"), "model/gltf-binary");
  EXPECT_EQ(long_name->status, 422);
  EXPECT_EQ(body_of(long_name)["errors"][0]["pointer"], "/name");
  EXPECT_EQ(body_of(c.Get("/api/v1/models"))["models"].size(), 1u);  // nothing was kept

  // Every compression and the VRM path upload.
  for (const char* file : {"avatar-quantized.glb", "avatar-webp.glb", "avatar-draco.glb", "tiny-vrm.glb"})
    EXPECT_FALSE(upload(c, file).id.empty()) << file;
}

std::string base64(const std::string& bytes) {
  static const char* const kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 2]));
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

// Issue #29: an image URI naming a file on the server's disk was read and then served to anyone.
TEST_F(Api, AnUploadNeverReadsTheServersFiles) {
  const std::string tiny = file_bytes("tiny.glb");
  // A real picture on the server's disk, and the ways a URI can reach it.
  const auto picture = std::filesystem::absolute(test::data_dir() / "eye.png");
  std::string climb;
  for (int i = 0; i < 16; ++i) climb += "../";
  const std::string relative = picture.relative_path().string();
  std::string encoded;
  for (int i = 0; i < 16; ++i) encoded += "%2e%2e/";
  const std::vector<std::string> uris = {
      picture.string(),                  // absolute
      climb + relative,                  // .. out of anywhere
      encoded + relative,                // the same, percent-encoded
      "file://" + picture.string(),      // a file: URI
      "http://127.0.0.1:1/picture.png",  // a network URI (nothing listens there)
      "picture.png",                     // "beside" an upload means nothing
      "/etc/passwd",                     // a file that is there but is no image
      "/no/such/file/anywhere.png",      // one that is not there
  };
  std::vector<std::string> details;
  for (const std::string& uri : uris) {
    auto r = c.Post("/api/v1/models", test::glb_with_image_uri(tiny, uri), "model/gltf-binary");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 422) << uri << ": " << r->body;
    const json body = body_of(r);
    ASSERT_FALSE(body["errors"].empty()) << r->body;
    EXPECT_EQ(body["errors"][0]["pointer"], "/images/0/uri") << uri;
    // Never the server's paths: not its data, not its checkout.
    EXPECT_EQ(r->body.find(dir.string()), std::string::npos) << r->body;
    EXPECT_EQ(r->body.find(test::source_dir().string()), std::string::npos) << r->body;
    details.push_back(body["detail"]);
  }
  // The answer is the same whatever the URI names, there or not.
  for (const std::string& d : details) EXPECT_EQ(d, details.front());
  // A buffer is held to the same rule.
  const std::string outside_buffer = test::edited_glb(tiny, [](json& d) {
    d["buffers"].push_back({{"uri", "/etc/passwd"}, {"byteLength", 16}});
  });
  auto buffer = c.Post("/api/v1/models", outside_buffer, "model/gltf-binary");
  ASSERT_EQ(buffer->status, 422) << buffer->body;
  EXPECT_EQ(body_of(buffer)["errors"][0]["pointer"], "/buffers/1/uri");
  EXPECT_EQ(body_of(c.Get("/api/v1/models"))["models"].size(), 1u);  // nothing was kept

  // An image inside the file (a data: URI) is read, and served as it was sent.
  std::ifstream in(picture, std::ios::binary);
  const std::string png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const Model inside = upload(c, test::glb_with_image_uri(tiny, "data:image/png;base64," + base64(png)));
  ASSERT_FALSE(inside.id.empty());
  auto served = c.Get("/api/v1/models/" + inside.id + "/textures/texture-0.png");
  ASSERT_EQ(served->status, 200);
  EXPECT_EQ(served->body, png);
}

TEST(ApiModels, AnUploadPastTheServersSizeLimitIs413) {
  const auto dir = test::temporary_directory("api-model-limit");
  Server server(dir / "data", {"--model-size-limit", "1"});
  ASSERT_GT(server.port(), 0);
  Client c = server.client();
  auto r = c.Post("/api/v1/models", file_bytes("avatar.glb"), "model/gltf-binary");  // 1.7 MB
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413);
  EXPECT_EQ(c.Post("/api/v1/models", file_bytes("tiny.glb"), "model/gltf-binary")->status, 201);
}

}  // namespace
}  // namespace mien
