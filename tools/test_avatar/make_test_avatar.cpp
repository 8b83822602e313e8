// Makes avatars to test "your own avatar in" with (docs/interchange.md): the default head
// rebuilt the way a Ready Player Me avatar is made, not the way Mien's asset is.
//
// - Meshes Wolf3D_Head (skin, lips, brows, hair, ears, …), Wolf3D_Teeth (teeth, tongue), EyeLeft
//   and EyeRight, each with the morph targets that move it, named by ARKit (mouthSmileLeft, …) and
//   the 15 Oculus visemes (viseme_sil … viseme_U), in its own mesh.extras.targetNames: so targets
//   of one name span meshes, and lists differ.
// - A skeleton Hips > Spine > Neck > Head > LeftEye, RightEye with inverse bind matrices; no jaw
//   bone: the jaw's opening is baked into jawOpen, as ARKit avatars have it.
// - Left and right shapes split the head's symmetric ones with a smooth ramp across the middle,
//   so that both at 1 are the whole shape.
//
//   make_test_avatar OUT_DIR   →   avatar.glb, avatar-quantized.glb (KHR_mesh_quantization:
//   positions and morph deltas as normalised shorts folded into the inverse binds, normals as
//   bytes, texture coordinates as unsigned shorts), avatar-webp.glb (EXT_texture_webp),
//   avatar-meshopt.glb (every vertex and index view through meshoptimizer's encoders, under
//   EXT_meshopt_compression with a fallback buffer) and avatar-draco.glb (every primitive through
//   Draco's encoder, sequential so the morph targets keep their vertex order, under
//   KHR_draco_mesh_compression)
//   avatar-body.glb is avatar.glb with a torso below the head (full-body avatars' framing);
//   avatar-tpose.glb and avatar-apose.glb add skinned arms, raised sideways and 45° down.
//   make_test_avatar --tiny OUT_DIR   →   tetrahedra: tiny.glb, tiny-vrm.glb (VRM 1.0 names only),
//   tiny-meshopt.glb, tiny-draco.glb (the fuzzer's seeds), and nameless.glb (names the rig does
//   not know: what an upload that cannot be rigged looks like)
#include <tiny_gltf.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>
#include <glm/trigonometric.hpp>

#include "mien/animation/lipsync.hpp"
#include "mien/io/arkit.hpp"
#include "mien/media/image.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/expressions.hpp"
#include "mien/model/face_model.hpp"
#include "mien/model/parameters.hpp"
#include "test_avatar/compressed_variants.hpp"
#include "test_avatar/glb_builder.hpp"
#include "test_avatar/tiny_avatars.hpp"

namespace {

using namespace mien;
using namespace mien::test_avatar;
namespace fs = std::filesystem;

struct Shape {
  std::string name;
  std::vector<glm::vec3> delta;  // per model vertex
};

// The shapes: for each ARKit shape that one parameter drives fully, the whole pose at that value
// less the rest (so jawOpen holds the jaw's rotation), split left/right where the name says.
std::vector<Shape> bake_shapes(const FaceModel& model, const ArkitMapping& mapping) {
  const ParameterValues rest_values = default_parameters(model);
  auto rest = deform(model, rest_values);
  std::vector<Shape> shapes;
  for (size_t s = 0; s < kArkitShapeCount; ++s) {
    const auto& drivers = mapping.drivers_of(s);
    if (drivers.empty()) continue;
    const ArkitMapping::Driver& d = drivers.front();
    if (d.keys.size() != 2) continue;
    // The primary driver only, and only where it reaches a whole shape (cheekSquint at 0.4 is
    // the smile's, already in mouthSmile*).
    const auto& full = d.keys[0].second > d.keys[1].second ? d.keys[0] : d.keys[1];
    if (full.second != 1.0) continue;
    ParameterValues values = rest_values;
    values[d.parameter] = full.first;
    auto posed = deform(model, values);
    Shape shape{std::string(kArkitShapes[s]), std::vector<glm::vec3>(model.vertex_count())};
    const bool left = shape.name.find("Left") != std::string::npos;
    const bool right = shape.name.find("Right") != std::string::npos;
    for (size_t v = 0; v < model.vertex_count(); ++v) {
      const float x = model.rest_positions[v].x;
      // Subject's left is +x; a 1 cm ramp across the middle.
      const float to_left = std::clamp(0.5f + x / 2.0f, 0.0f, 1.0f);
      const float share = left ? to_left : right ? 1.0f - to_left : 1.0f;
      shape.delta[v] = share * (posed->positions[v] - rest->positions[v]);
    }
    // ARKit's eye shapes move one eye each: keep the ones the eye bones do not do.
    if (shape.name.rfind("eyeLook", 0) == 0) continue;
    shapes.push_back(std::move(shape));
  }
  // And, as Ready Player Me avatars carry beside ARKit's, a shape per viseme (viseme_aa, …): the
  // default head's mouth in that viseme (core/data/visemes.json) less the rest.
  auto visemes = ExpressionLibrary::load_visemes(default_data_dir() / "visemes.json", model);
  if (!visemes.ok()) throw std::runtime_error(visemes.error().message);
  for (const VisemeShape& v : kVisemeShapes) {
    const Expression* viseme = visemes->find(std::string(v.viseme));
    if (!viseme) throw std::runtime_error("visemes.json has no viseme " + std::string(v.viseme));
    auto posed = deform(model, viseme->values);
    Shape shape{std::string(v.shape), std::vector<glm::vec3>(model.vertex_count())};
    for (size_t i = 0; i < model.vertex_count(); ++i) shape.delta[i] = posed->positions[i] - rest->positions[i];
    shapes.push_back(std::move(shape));
  }
  return shapes;
}

enum class Arms { none, t_pose, a_pose };

struct Options {
  bool quantized = false;
  bool webp = false;
  bool body = false;       // and a torso below the head, as full-body avatars have
  Arms arms = Arms::none;  // and skinned arms, raised as full-body files stand at rest
};

// A mesh of one plain-coloured primitive, double-sided (its winding does not matter then), on a
// node of its own (skinned by `skin`, or −1 to follow its node); the node's index.
int add_plain_mesh(Writer& w, tinygltf::Primitive primitive, const std::string& name, std::vector<double> colour,
                   int skin) {
  tinygltf::Model& gltf = w.gltf;
  tinygltf::Material material;
  material.name = name;
  material.pbrMetallicRoughness.baseColorFactor = std::move(colour);
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.doubleSided = true;
  gltf.materials.push_back(material);
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.material = int(gltf.materials.size() - 1);
  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(primitive);
  gltf.meshes.push_back(mesh);
  tinygltf::Node node;
  node.name = name;
  node.mesh = int(gltf.meshes.size() - 1);
  node.skin = skin;
  gltf.nodes.push_back(node);
  return int(gltf.nodes.size() - 1);
}

// Arms as Ready Player Me and Mixamo files have them: LeftShoulder → LeftArm → LeftForeArm →
// LeftHand under the spine (the subject's left at +x), raised sideways (T) or 45° down (A), each
// arm two boxes skinned to its upper arm and forearm.
void add_arms(Writer& w, const glm::vec3& head, const glm::vec3& spine, Arms arms, int spine_node,
              std::vector<int>& scene_nodes) {
  tinygltf::Model& gltf = w.gltf;
  const float down = arms == Arms::t_pose ? 0.0f : glm::radians(45.0f);
  std::vector<int> skin_joints;
  std::vector<glm::vec3> skin_pivots;
  std::vector<float> positions;
  std::vector<uint8_t> joints;
  std::vector<float> weights;
  std::vector<uint32_t> indices;
  for (const float side : {1.0f, -1.0f}) {
    const std::string prefix = side > 0 ? "Left" : "Right";
    const glm::vec3 along(side * std::cos(down), -std::sin(down), 0.0f);
    const glm::vec3 clavicle = head + glm::vec3(side * 6, -15, -2), shoulder = head + glm::vec3(side * 15, -16, -2);
    const glm::vec3 elbow = shoulder + 27.0f * along, wrist = elbow + 25.0f * along;
    const glm::vec3 pivots[4] = {clavicle, shoulder, elbow, wrist};
    const char* names[4] = {"Shoulder", "Arm", "ForeArm", "Hand"};
    int up = spine_node;
    glm::vec3 up_pivot = spine;
    for (int b = 0; b < 4; ++b) {
      tinygltf::Node node;
      node.name = prefix + names[b];
      const glm::vec3 t = pivots[b] - up_pivot;
      node.translation = {t.x, t.y, t.z};
      gltf.nodes.push_back(node);
      const int index = int(gltf.nodes.size() - 1);
      gltf.nodes[size_t(up)].children.push_back(index);
      if (b == 1 || b == 2) {
        skin_joints.push_back(index);
        skin_pivots.push_back(pivots[b]);
      }
      up = index;
      up_pivot = pivots[b];
    }
    // Two boxes, 8 cm thick: shoulder to elbow on the upper arm, elbow to wrist on the forearm.
    const glm::vec3 across = glm::normalize(glm::cross(along, glm::vec3(0, 0, 1))), depth(0, 0, 1);
    const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
    for (int segment = 0; segment < 2; ++segment) {
      const glm::vec3 a = segment == 0 ? shoulder : elbow, b = segment == 0 ? elbow : wrist;
      const uint8_t joint = uint8_t(skin_joints.size() - 2 + size_t(segment));
      for (const auto& face : faces) {
        const uint32_t first = uint32_t(positions.size() / 3);
        for (int c : face) {
          const glm::vec3 p = (c & 4 ? b : a) + (c & 2 ? 4.0f : -4.0f) * across + (c & 1 ? 4.0f : -4.0f) * depth;
          positions.insert(positions.end(), {p.x, p.y, p.z});
          joints.insert(joints.end(), {joint, 0, 0, 0});
          weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
        }
        indices.insert(indices.end(), {first, first + 1, first + 2, first, first + 2, first + 3});
      }
    }
  }
  std::vector<float> inverse_bind;
  for (const glm::vec3& pivot : skin_pivots) {
    glm::mat4 m(1.0f);
    m[3] = glm::vec4(-pivot, 1.0f);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) inverse_bind.push_back(m[c][r]);
  }
  tinygltf::Skin skin;
  skin.name = "Arms";
  skin.joints = skin_joints;
  skin.inverseBindMatrices =
      w.accessor(inverse_bind, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, skin_joints.size());
  gltf.skins.push_back(skin);
  glm::vec3 mn(INFINITY), mx(-INFINITY);
  for (size_t i = 0; i < positions.size(); i += 3) {
    mn = glm::min(mn, glm::vec3(positions[i], positions[i + 1], positions[i + 2]));
    mx = glm::max(mx, glm::vec3(positions[i], positions[i + 1], positions[i + 2]));
  }
  tinygltf::Primitive primitive;
  const size_t n = positions.size() / 3;
  primitive.attributes["POSITION"] = w.accessor(positions, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n, false,
                                                {mn.x, mn.y, mn.z}, {mx.x, mx.y, mx.z}, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["JOINTS_0"] = w.accessor(joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, n,
                                                false, {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["WEIGHTS_0"] = w.accessor(weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, n, false,
                                                 {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.indices = w.accessor(indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size(),
                                 false, {}, {}, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  scene_nodes.push_back(
      add_plain_mesh(w, primitive, "Wolf3D_Body", {0.87, 0.66, 0.55, 1.0}, int(gltf.skins.size() - 1)));
}

int16_t to_short(float v) {
  return int16_t(std::lround(std::clamp(v, -1.0f, 1.0f) * 32767.0f));
}

void write_avatar(const FaceModel& model, const std::vector<Shape>& shapes, const Options& o, const fs::path& file) {
  Writer w;
  tinygltf::Model& gltf = w.gltf;
  gltf.asset.version = "2.0";
  gltf.asset.generator = "mien make_test_avatar";
  if (o.quantized) {
    gltf.extensionsUsed.push_back("KHR_mesh_quantization");
    gltf.extensionsRequired.push_back("KHR_mesh_quantization");
  }
  if (o.webp) {
    gltf.extensionsUsed.push_back("EXT_texture_webp");
    gltf.extensionsRequired.push_back("EXT_texture_webp");
  }

  // Skeleton: nodes 0 Hips, 1 Spine, 2 Neck, 3 Head, 4 LeftEye, 5 RightEye; meshes follow.
  const glm::vec3 head = model.joints[size_t(model.find_joint("head"))].pivot;
  const glm::vec3 eye_l = model.joints[size_t(model.find_joint("eye_l"))].pivot;
  const glm::vec3 eye_r = model.joints[size_t(model.find_joint("eye_r"))].pivot;
  const glm::vec3 neck = model.joints[size_t(model.find_joint("neck"))].pivot;
  const glm::vec3 hips = head + glm::vec3(0, -40, 0), spine = head + glm::vec3(0, -25, 0);
  const glm::vec3 pivots[6] = {hips, spine, neck, head, eye_l, eye_r};
  const char* names[6] = {"Hips", "Spine", "Neck", "Head", "LeftEye", "RightEye"};
  const int parents[6] = {-1, 0, 1, 2, 3, 3};
  for (int b = 0; b < 6; ++b) {
    tinygltf::Node node;
    node.name = names[b];
    const glm::vec3 t = parents[b] < 0 ? pivots[b] : pivots[b] - pivots[parents[b]];
    node.translation = {t.x, t.y, t.z};
    gltf.nodes.push_back(node);
    if (parents[b] >= 0) gltf.nodes[size_t(parents[b])].children.push_back(b);
  }

  // Which mesh each surface goes to.
  auto mesh_of = [&](const Surface& s) -> std::string {
    if (s.name == "teeth_upper" || s.name == "teeth_lower" || s.name == "tongue" ||
        s.name.find("teeth") != std::string::npos || s.name.find("tongue") != std::string::npos ||
        s.name.find("gum") != std::string::npos)
      return "Wolf3D_Teeth";
    const uint32_t v = s.first_vertex;
    const int j = model.joint_indices[v][0];
    if (model.joints[size_t(j)].name == "eye_l") return "EyeLeft";
    if (model.joints[size_t(j)].name == "eye_r") return "EyeRight";
    return "Wolf3D_Head";
  };
  // A vertex's joints in the skin (0 Spine, 1 Neck, 2 Head, 3 LeftEye, 4 RightEye) with its
  // weights, from the default head's: its body follows the spine, the jaw's share goes to the head
  // (the jaw is in jawOpen).
  auto skin_influences = [&](uint32_t v) {
    std::array<float, 5> by_bone{};
    for (int k = 0; k < kInfluencesPerVertex; ++k) {
      const std::string& j = model.joints[size_t(model.joint_indices[v][k])].name;
      const int bone = j == "body" ? 0 : j == "neck" ? 1 : j == "eye_l" ? 3 : j == "eye_r" ? 4 : 2;
      by_bone[size_t(bone)] += model.joint_weights[v][k];
    }
    std::array<uint8_t, 4> joints{};
    std::array<float, 4> weights{};
    size_t used = 0;
    for (size_t b = 0; b < by_bone.size() && used < 4; ++b)
      if (by_bone[b] > 0.0f) {
        joints[used] = uint8_t(b);
        weights[used++] = by_bone[b];
      }
    return std::pair{joints, weights};
  };

  // Quantisation: positions as (q × extent + centre), folded into the inverse binds.
  const glm::vec3 centre = 0.5f * (model.bounds_min + model.bounds_max);
  const float extent = 0.5f * glm::length(model.bounds_max - model.bounds_min) * 1.01f;
  std::vector<float> inverse_bind;
  for (int b : {1, 2, 3, 4, 5}) {
    glm::mat4 m(1.0f);
    m[3] = glm::vec4(-pivots[b], 1.0f);
    if (o.quantized)
      m = m * glm::mat4(glm::vec4(extent, 0, 0, 0), glm::vec4(0, extent, 0, 0), glm::vec4(0, 0, extent, 0),
                        glm::vec4(centre, 1.0f));
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) inverse_bind.push_back(m[c][r]);
  }
  tinygltf::Skin skin;
  skin.name = "Armature";
  skin.joints = {1, 2, 3, 4, 5};
  skin.skeleton = 0;
  skin.inverseBindMatrices = w.accessor(inverse_bind, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 5);
  gltf.skins.push_back(skin);

  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  gltf.samplers.push_back(sampler);
  std::map<fs::path, int> textures;
  auto texture_of = [&](const fs::path& png) {
    if (textures.count(png)) return textures[png];
    std::ifstream in(png, std::ios::binary);
    std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::string mime = "image/png";
    if (o.webp) {
      auto image = read_image(png);
      auto encoded = encode_image(*image, ImageFormat::webp);
      if (!encoded.ok()) throw std::runtime_error("webp: " + encoded.error().message);
      bytes.assign(encoded->begin(), encoded->end());
      mime = "image/webp";
    }
    tinygltf::Image image;
    image.name = png.stem().string();
    image.mimeType = mime;
    image.bufferView = w.view(bytes.data(), bytes.size());
    gltf.images.push_back(image);
    tinygltf::Texture texture;
    texture.sampler = 0;
    if (o.webp) {
      tinygltf::Value::Object ext{{"source", tinygltf::Value(int(gltf.images.size() - 1))}};
      texture.extensions["EXT_texture_webp"] = tinygltf::Value(ext);
    } else {
      texture.source = int(gltf.images.size() - 1);
    }
    gltf.textures.push_back(texture);
    return textures[png] = int(gltf.textures.size() - 1);
  };

  std::map<std::string, tinygltf::Mesh> meshes;
  std::map<std::string, std::vector<std::string>> mesh_targets;
  // Each mesh's targets: those that move any of its vertices.
  for (const Surface& s : model.surfaces) {
    auto& list = mesh_targets[mesh_of(s)];
    for (const Shape& shape : shapes) {
      bool moves = false;
      for (uint32_t v = s.first_vertex; v < s.first_vertex + s.vertex_count && !moves; ++v)
        moves = glm::length(shape.delta[v]) > 1e-6f;
      if (moves && std::find(list.begin(), list.end(), shape.name) == list.end()) list.push_back(shape.name);
    }
  }
  for (const Surface& s : model.surfaces) {
    const std::string mesh_name = mesh_of(s);
    tinygltf::Mesh& mesh = meshes[mesh_name];
    mesh.name = mesh_name;
    tinygltf::Primitive primitive;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    const size_t n = s.vertex_count;
    std::vector<float> positions, normals, uvs, weights;
    std::vector<int16_t> qpositions;
    std::vector<int8_t> qnormals;
    std::vector<uint16_t> quvs;
    std::vector<uint8_t> joints;
    std::vector<double> lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
    for (uint32_t v = s.first_vertex; v < s.first_vertex + n; ++v) {
      const glm::vec3 p = model.rest_positions[v], nrm = model.rest_normals[v];
      const glm::vec2 uv = model.uvs[v];
      if (o.quantized) {
        const glm::vec3 q = (p - centre) / extent;
        for (int c = 0; c < 3; ++c) {
          qpositions.push_back(to_short(q[c]));
          lo[size_t(c)] = std::min(lo[size_t(c)], double(qpositions.back()));
          hi[size_t(c)] = std::max(hi[size_t(c)], double(qpositions.back()));
        }
        qpositions.push_back(0);  // pad to 8 bytes: vertex attributes align to 4
        for (int c = 0; c < 3; ++c) qnormals.push_back(int8_t(std::lround(nrm[c] * 127.0f)));
        qnormals.push_back(0);
        quvs.push_back(uint16_t(std::lround(std::clamp(uv.x, 0.0f, 1.0f) * 65535.0f)));
        quvs.push_back(uint16_t(std::lround(std::clamp(uv.y, 0.0f, 1.0f) * 65535.0f)));
      } else {
        positions.insert(positions.end(), {p.x, p.y, p.z});
        for (int c = 0; c < 3; ++c) {
          lo[size_t(c)] = std::min(lo[size_t(c)], double(p[c]));
          hi[size_t(c)] = std::max(hi[size_t(c)], double(p[c]));
        }
        normals.insert(normals.end(), {nrm.x, nrm.y, nrm.z});
        uvs.insert(uvs.end(), {uv.x, uv.y});
      }
      const auto [bones, bone_weights] = skin_influences(v);
      joints.insert(joints.end(), bones.begin(), bones.end());
      weights.insert(weights.end(), bone_weights.begin(), bone_weights.end());
    }
    if (o.quantized) {
      tinygltf::Accessor a;
      a.bufferView = w.view(qpositions.data(), qpositions.size() * 2, TINYGLTF_TARGET_ARRAY_BUFFER);
      w.gltf.bufferViews.back().byteStride = 8;
      a.componentType = TINYGLTF_COMPONENT_TYPE_SHORT;
      a.normalized = true;
      a.type = TINYGLTF_TYPE_VEC3;
      a.count = n;
      // Bounds of a normalised accessor are its stored values.
      a.minValues = lo;
      a.maxValues = hi;
      gltf.accessors.push_back(a);
      primitive.attributes["POSITION"] = int(gltf.accessors.size() - 1);
      tinygltf::Accessor an;
      an.bufferView = w.view(qnormals.data(), qnormals.size(), TINYGLTF_TARGET_ARRAY_BUFFER);
      w.gltf.bufferViews.back().byteStride = 4;
      an.componentType = TINYGLTF_COMPONENT_TYPE_BYTE;
      an.normalized = true;
      an.type = TINYGLTF_TYPE_VEC3;
      an.count = n;
      gltf.accessors.push_back(an);
      primitive.attributes["NORMAL"] = int(gltf.accessors.size() - 1);
      primitive.attributes["TEXCOORD_0"] = w.accessor(quvs, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC2,
                                                      n, true, {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
    } else {
      primitive.attributes["POSITION"] = w.accessor(positions, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n,
                                                    false, lo, hi, TINYGLTF_TARGET_ARRAY_BUFFER);
      primitive.attributes["NORMAL"] = w.accessor(normals, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n, false,
                                                  {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
      primitive.attributes["TEXCOORD_0"] = w.accessor(uvs, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, n, false,
                                                      {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    primitive.attributes["JOINTS_0"] = w.accessor(joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, n,
                                                  false, {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
    primitive.attributes["WEIGHTS_0"] = w.accessor(weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, n, false,
                                                   {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
    std::vector<uint32_t> indices;
    for (uint32_t i = s.first_index; i < s.first_index + s.index_count; ++i)
      indices.push_back(model.indices[i] - s.first_vertex);
    primitive.indices = w.accessor(indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size(),
                                   false, {}, {}, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    for (const std::string& target_name : mesh_targets[mesh_name]) {
      const Shape& shape =
          *std::find_if(shapes.begin(), shapes.end(), [&](const Shape& x) { return x.name == target_name; });
      std::vector<float> d;
      std::vector<int16_t> qd;
      std::vector<double> dlo{1e9, 1e9, 1e9}, dhi{-1e9, -1e9, -1e9};
      for (uint32_t v = s.first_vertex; v < s.first_vertex + n; ++v) {
        for (int c = 0; c < 3; ++c) {
          const float value = shape.delta[v][c];
          if (o.quantized) qd.push_back(to_short(value / extent));
          d.push_back(value);
          const double stored = o.quantized ? double(qd.back()) : double(value);
          dlo[size_t(c)] = std::min(dlo[size_t(c)], stored);
          dhi[size_t(c)] = std::max(dhi[size_t(c)], stored);
        }
        if (o.quantized) qd.push_back(0);  // 8-byte elements: attributes align to 4
      }
      int accessor;
      if (o.quantized) {
        accessor = w.accessor(qd, TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_TYPE_VEC3, n, true, dlo, dhi,
                              TINYGLTF_TARGET_ARRAY_BUFFER);
        w.gltf.bufferViews.back().byteStride = 8;
      } else {
        accessor = w.accessor(d, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n, false, dlo, dhi,
                              TINYGLTF_TARGET_ARRAY_BUFFER);
      }
      primitive.targets.push_back({{"POSITION", accessor}});
    }
    tinygltf::Material material;
    material.name = s.material.name;
    material.doubleSided = s.material.double_sided;
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = s.material.roughness;
    material.pbrMetallicRoughness.baseColorFactor = {s.material.base_color.x, s.material.base_color.y,
                                                     s.material.base_color.z, 1.0};
    if (!s.material.texture.empty()) {
      material.pbrMetallicRoughness.baseColorTexture.index = texture_of(s.material.texture);
      material.pbrMetallicRoughness.baseColorFactor = {1, 1, 1, 1};
    }
    gltf.materials.push_back(material);
    primitive.material = int(gltf.materials.size() - 1);
    mesh.primitives.push_back(primitive);
  }
  tinygltf::Scene scene;
  scene.nodes = {0};
  if (o.body) {
    // A box from the collarbones to the hips, a child of Spine (no skin: it follows its node).
    const glm::vec3 lo = glm::vec3(-18, -48, -12), hi = glm::vec3(18, -12, 8);  // about the head's pivot
    std::vector<float> corners;
    std::vector<uint32_t> indices;
    const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
    for (const auto& face : faces) {
      const uint32_t first = uint32_t(corners.size() / 3);
      for (int c : face) {
        const glm::vec3 p = head - spine + glm::vec3(c & 4 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 1 ? hi.z : lo.z);
        corners.insert(corners.end(), {p.x, p.y, p.z});
      }
      indices.insert(indices.end(), {first, first + 1, first + 2, first, first + 2, first + 3});
    }
    glm::vec3 mn(INFINITY), mx(-INFINITY);
    for (size_t i = 0; i < corners.size(); i += 3) {
      mn = glm::min(mn, glm::vec3(corners[i], corners[i + 1], corners[i + 2]));
      mx = glm::max(mx, glm::vec3(corners[i], corners[i + 1], corners[i + 2]));
    }
    tinygltf::Primitive primitive;
    primitive.attributes["POSITION"] =
        w.accessor(corners, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, corners.size() / 3, false,
                   {mn.x, mn.y, mn.z}, {mx.x, mx.y, mx.z}, TINYGLTF_TARGET_ARRAY_BUFFER);
    primitive.indices = w.accessor(indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size(),
                                   false, {}, {}, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    const int torso = add_plain_mesh(w, primitive, "Wolf3D_Outfit_Top", {0.2, 0.3, 0.6, 1.0}, -1);
    gltf.nodes[1].children.push_back(torso);  // under Spine
  }
  if (o.arms != Arms::none) add_arms(w, head, spine, o.arms, 1, scene.nodes);
  for (auto& [mesh_name, mesh] : meshes) {
    tinygltf::Value::Array names;
    for (const std::string& t : mesh_targets[mesh_name]) names.emplace_back(t);
    mesh.extras = tinygltf::Value(tinygltf::Value::Object{{"targetNames", tinygltf::Value(names)}});
    mesh.weights.assign(mesh_targets[mesh_name].size(), 0.0);
    gltf.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = mesh_name;
    node.mesh = int(gltf.meshes.size() - 1);
    node.skin = 0;
    gltf.nodes.push_back(node);
    scene.nodes.push_back(int(gltf.nodes.size() - 1));
  }
  gltf.scenes.push_back(scene);
  gltf.defaultScene = 0;
  w.add_buffer();
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&gltf, file.string(), true, true, false, true))
    throw std::runtime_error("cannot write " + file.string());
}

}  // namespace

int main(int argc, char** argv) {
  const bool tiny = argc == 3 && std::string(argv[1]) == "--tiny";
  const bool help = argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h");
  if ((argc != 2 && !tiny) || help || (argc == 2 && argv[1][0] == '-')) {
    std::fprintf(help ? stdout : stderr, "usage: make_test_avatar [--tiny] OUT_DIR\n");
    return help ? 0 : 2;
  }
  try {
    if (tiny) {
      const fs::path out = argv[2];
      fs::create_directories(out);
      write_tiny(out / "tiny.glb", TinyNames::arkit);
      write_tiny(out / "tiny-vrm.glb", TinyNames::vrm);
      write_tiny(out / "nameless.glb", TinyNames::none);
      meshopt_variant(out / "tiny.glb", out / "tiny-meshopt.glb");
      draco_variant(out / "tiny.glb", out / "tiny-draco.glb");
      return 0;
    }
    auto model = FaceModel::load(default_face_path());
    if (!model.ok()) throw std::runtime_error(model.error().message);
    auto mapping = ArkitMapping::shared(**model);
    if (!mapping) throw std::runtime_error("no ARKit mapping");
    const std::vector<Shape> shapes = bake_shapes(**model, *mapping);
    const fs::path out = argv[1];
    fs::create_directories(out);
    write_avatar(**model, shapes, {}, out / "avatar.glb");
    write_avatar(**model, shapes, {.quantized = true}, out / "avatar-quantized.glb");
    write_avatar(**model, shapes, {.webp = true}, out / "avatar-webp.glb");
    write_avatar(**model, shapes, {.body = true}, out / "avatar-body.glb");
    write_avatar(**model, shapes, {.body = true, .arms = Arms::t_pose}, out / "avatar-tpose.glb");
    write_avatar(**model, shapes, {.body = true, .arms = Arms::a_pose}, out / "avatar-apose.glb");
    meshopt_variant(out / "avatar.glb", out / "avatar-meshopt.glb");
    draco_variant(out / "avatar.glb", out / "avatar-draco.glb");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_test_avatar: %s\n", e.what());
    return 1;
  }
  return 0;
}
