// The avatar reader (mien/io/avatar.hpp): any glb's meshes at rest as one FaceModel, with the rig
// derived from its morph target and bone names.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <set>

#include <tiny_gltf.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>
#include <nlohmann/json.hpp>

#include "io/arm_pose.hpp"
#include "io/gltf_accessors.hpp"
#include "io/gltf_compression.hpp"
#include "io/gltf_resources.hpp"
#include "io/gltf_value.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/base/text.hpp"
#include "mien/io/arkit.hpp"
#include "mien/io/avatar.hpp"
#include "mien/media/image.hpp"

namespace mien {
namespace {

using nlohmann::json;

Error avatar_error(const std::string& what) {
  return Error{"avatar: " + what, ErrorCode::invalid_input};
}

// A node's name without the prefixes rigs put before bone names ("mixamorig:Head",
// "CC_Base_Head", "J_Bip_C_Head", "Armature|Head"), lower case.
std::string bone_key(std::string_view name) {
  std::string key = ascii_lowercase(name);
  for (const char* prefix : {"mixamorig:", "mixamorig_", "cc_base_", "j_bip_c_", "j_bip_l_", "j_bip_r_", "j_adj_l_",
                             "j_adj_r_", "armature|", "armature_"})
    if (key.rfind(prefix, 0) == 0) {
      // Keep the side the prefix named.
      const std::string side = std::string(prefix).find("_l_") != std::string::npos   ? "left"
                               : std::string(prefix).find("_r_") != std::string::npos ? "right"
                                                                                      : "";
      key = side + key.substr(std::string(prefix).size());
    }
  std::string out;
  for (char c : key)
    if (std::isalnum(static_cast<unsigned char>(c))) out += c;
  return out;
}

// The bones Mien's joints stand for, by the names avatars give them.
// Parents come first: the neck above the head, the jaw and eyes below it.
enum Role { kNeck, kHead, kJaw, kLeftEye, kRightEye, kRoleCount };
const char* const kRoleNames[kRoleCount] = {"neck", "head", "jaw", "eye_l", "eye_r"};
bool role_matches(Role role, const std::string& key) {
  static const std::vector<std::vector<std::string>> names = {
      {"neck", "neck1", "neckbase"},
      {"head"},
      {"jaw", "jawroot", "lowerjaw", "jawbone"},
      {"lefteye", "eyel", "eyeleft", "lefteyeball", "leye", "faceeyeleft", "lefteye1", "lefteyebone"},
      {"righteye", "eyer", "eyeright", "righteyeball", "reye", "faceeyeright", "righteye1", "righteyebone"}};
  for (const std::string& n : names[size_t(role)])
    if (key == n) return true;
  return role == kLeftEye    ? key == "lefteyeball" || key == "leftfaceeye"
         : role == kRightEye ? key == "righteyeball" || key == "rightfaceeye"
                             : false;
}

glm::mat4 local_matrix(const tinygltf::Node& node) {
  if (node.matrix.size() == 16) {
    glm::mat4 m;
    for (int i = 0; i < 16; ++i) glm::value_ptr(m)[i] = float(node.matrix[size_t(i)]);
    return m;
  }
  glm::mat4 m(1.0f);
  if (node.translation.size() == 3)
    m = glm::translate(m,
                       glm::vec3(float(node.translation[0]), float(node.translation[1]), float(node.translation[2])));
  if (node.rotation.size() == 4)
    m = m * glm::mat4_cast(glm::quat(float(node.rotation[3]), float(node.rotation[0]), float(node.rotation[1]),
                                     float(node.rotation[2])));
  if (node.scale.size() == 3)
    m = glm::scale(m, glm::vec3(float(node.scale[0]), float(node.scale[1]), float(node.scale[2])));
  return m;
}

std::string extension_of(const std::string& mime) {
  if (mime == "image/jpeg") return ".jpg";
  if (mime == "image/webp") return ".webp";
  return ".png";
}

struct Loaded {
  tinygltf::Model gltf;
  std::vector<int> parent;        // per node, -1 for roots
  std::vector<glm::mat4> global;  // per node, at rest
};

}  // namespace

Result<std::shared_ptr<const FaceModel>> load_avatar(std::span<const uint8_t> glb, const FaceModel& reference,
                                                     const std::string& name, const std::filesystem::path& texture_dir,
                                                     const AvatarLimits& limits,
                                                     const std::filesystem::path& resource_folder) {
  if (glb.size() > limits.max_bytes)
    return avatar_error("the file has " + std::to_string(glb.size()) + " bytes, more than the " +
                        std::to_string(limits.max_bytes) + " an avatar may have");
  const std::string_view file(reinterpret_cast<const char*>(glb.data()), glb.size());
  const bool binary = glb.size() >= 12 && file.substr(0, 4) == "glTF";
  // JSON glTF names its buffers as files, so it is read only where it has a folder (on disk).
  const size_t first_char = file.find_first_not_of(" \t\r\n");
  const bool text = !binary && !resource_folder.empty() && first_char != file.npos && file[first_char] == '{';
  if (!binary && !text) return avatar_error("not a binary glTF (.glb): it does not start with 'glTF'");
  // Images and buffers come from inside the file; from disk, also from files beside it.
  const io::ResourceFolder resources{resource_folder};
  if (Status s = io::check_resource_uris(io::gltf_document_text(file), resources); !s.ok()) {
    Error e = s.error();
    e.message = "avatar: " + e.message;
    return e;
  }
  Loaded in;
  {
    tinygltf::TinyGLTF loader;
    loader.SetFsCallbacks(io::confined_file_access(resources));
    // Images stay encoded: their bytes are written out as they are.
    loader.SetImageLoader(
        [](tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes,
           int size, void*) {
          image->image.assign(bytes, bytes + size);
          return true;
        },
        nullptr);
    std::string error, warning;
    bool loaded = false;
    if (binary) {
      auto readable = io::readable_by_tinygltf(glb);
      if (!readable.ok()) return avatar_error(readable.error().message);
      loaded = loader.LoadBinaryFromMemory(&in.gltf, &error, &warning, readable->data(), unsigned(readable->size()),
                                           resource_folder.string());
    } else {
      loaded = loader.LoadASCIIFromString(&in.gltf, &error, &warning, file.data(), unsigned(file.size()),
                                          resource_folder.string());
    }
    if (!loaded) return avatar_error(error.empty() ? "tinygltf could not read it" : error);
  }
  const tinygltf::Model& gltf = in.gltf;
  static const std::set<std::string> kUnderstood = {"KHR_mesh_quantization",
                                                    "EXT_texture_webp",
                                                    "EXT_meshopt_compression",
                                                    "KHR_draco_mesh_compression",
                                                    "KHR_materials_unlit",
                                                    "KHR_texture_transform",
                                                    "VRMC_vrm"};
  for (const std::string& required : gltf.extensionsRequired)
    if (!kUnderstood.count(required))
      return avatar_error("it requires the extension " + required + ", which Mien does not read");

  try {
    // Node tree and rest transforms.
    const size_t node_count = gltf.nodes.size();
    in.parent.assign(node_count, -1);
    for (size_t n = 0; n < node_count; ++n)
      for (int child : gltf.nodes[n].children) {
        if (child < 0 || size_t(child) >= node_count || in.parent[size_t(child)] >= 0)
          return avatar_error("the node tree is broken at node " + std::to_string(n));
        in.parent[size_t(child)] = int(n);
      }
    in.global.assign(node_count, glm::mat4(1.0f));
    std::vector<int> state(node_count, 0);
    std::function<void(size_t)> place = [&](size_t n) {
      if (state[n] == 2) return;
      if (state[n] == 1) throw std::runtime_error("the node tree has a cycle");
      state[n] = 1;
      const int up = in.parent[n];
      if (up >= 0) place(size_t(up));
      in.global[n] = (up >= 0 ? in.global[size_t(up)] : glm::mat4(1.0f)) * local_matrix(gltf.nodes[n]);
      state[n] = 2;
    };
    for (size_t n = 0; n < node_count; ++n) place(n);

    // The bones: VRM 1.0's humanoid table when there is one, else the names.
    std::array<int, kRoleCount> bone;
    bone.fill(-1);
    if (const auto vrm = gltf.extensions.find("VRMC_vrm"); vrm != gltf.extensions.end()) {
      const json v = io::to_json(vrm->second);
      const char* const keys[kRoleCount] = {"neck", "head", "jaw", "leftEye", "rightEye"};
      for (int r = 0; r < kRoleCount; ++r)
        if (v.contains("humanoid") && v["humanoid"].contains("humanBones") &&
            v["humanoid"]["humanBones"].contains(keys[r]))
          bone[size_t(r)] = v["humanoid"]["humanBones"][keys[r]].value("node", -1);
    }
    for (int& b : bone)
      if (b >= int(node_count)) b = -1;  // a humanoid table naming a node the file lacks (found by fuzzing)
    for (size_t n = 0; n < node_count; ++n) {
      const std::string key = bone_key(gltf.nodes[n].name);
      for (int r = 0; r < kRoleCount; ++r)
        if (bone[size_t(r)] < 0 && role_matches(Role(r), key)) bone[size_t(r)] = int(n);
    }
    auto is_below = [&](int node, int ancestor) {
      for (int n = node; n >= 0; n = in.parent[size_t(n)])
        if (n == ancestor) return true;
      return false;
    };

    auto model = std::make_shared<FaceModel>();
    model->name = name;
    // A neck bone counts only above the head bone: the head turns on it.
    if (bone[kNeck] >= 0 && (bone[kHead] < 0 || !is_below(bone[kHead], bone[kNeck]) || bone[kHead] == bone[kNeck]))
      bone[kNeck] = -1;
    // Joints: a root (what follows no such bone stays still), the neck, the head, then jaw and eyes.
    std::array<int, kRoleCount> joint_of_role;
    joint_of_role.fill(-1);
    model->joints.push_back({"root", -1, glm::vec3(0.0f)});
    for (int r = 0; r < kRoleCount; ++r) {
      if (bone[size_t(r)] < 0) continue;
      Joint joint;
      joint.name = kRoleNames[r];
      joint.pivot = glm::vec3(in.global[size_t(bone[size_t(r)])][3]);
      joint.parent = r == kHead ? std::max(joint_of_role[kNeck], 0)
                     : r != kNeck && joint_of_role[kHead] >= 0 && is_below(bone[size_t(r)], bone[kHead])
                         ? joint_of_role[kHead]
                         : 0;
      joint_of_role[size_t(r)] = int(model->joints.size());
      model->joints.push_back(joint);
    }
    // The Mien joint a node moves with: its nearest ancestor (or itself) that is one of the bones.
    auto joint_for_node = [&](int node) {
      for (int n = node; n >= 0; n = in.parent[size_t(n)])
        for (int r : {kJaw, kLeftEye, kRightEye, kHead, kNeck})
          if (bone[size_t(r)] == n) return joint_of_role[size_t(r)];
      return 0;
    };

    // Arms left raised (a T- or A-pose) hang at the sides: every vertex below is skinned by the
    // lowered arms. The file's own rest is kept for exports that ask for it.
    const std::vector<glm::mat4> file_global = in.global;
    {
      std::array<int, 2> vrm_arms = {-1, -1};
      if (const auto vrm = gltf.extensions.find("VRMC_vrm"); vrm != gltf.extensions.end()) {
        const json v = io::to_json(vrm->second);
        if (v.contains("humanoid") && v["humanoid"].contains("humanBones")) {
          const json& human = v["humanoid"]["humanBones"];
          if (human.contains("leftUpperArm")) vrm_arms[0] = human["leftUpperArm"].value("node", -1);
          if (human.contains("rightUpperArm")) vrm_arms[1] = human["rightUpperArm"].value("node", -1);
        }
      }
      std::vector<std::string> node_names(node_count), node_keys(node_count);
      for (size_t n = 0; n < node_count; ++n) {
        node_names[n] = gltf.nodes[n].name;
        node_keys[n] = bone_key(gltf.nodes[n].name);
      }
      model->rest_pose =
          io::relax_arms(io::find_upper_arms(node_keys, vrm_arms), node_names, node_keys, in.parent, in.global);
    }
    const bool relaxed = !model->rest_pose.empty();

    // VRM 1.0 expressions: named blends of morph targets, (mesh node, target, weight).
    std::map<std::string, std::vector<std::tuple<int, int, double>>> vrm_expressions;
    if (const auto vrm = gltf.extensions.find("VRMC_vrm"); vrm != gltf.extensions.end()) {
      const json v = io::to_json(vrm->second);
      if (v.contains("expressions") && v["expressions"].contains("preset"))
        for (const auto& [expression, body] : v["expressions"]["preset"].items())
          for (const json& bind : body.value("morphTargetBinds", json::array()))
            vrm_expressions["vrm:" + expression].emplace_back(bind.value("node", -1), bind.value("index", -1),
                                                              bind.value("weight", 1.0));
    }

    io::GltfSource source{gltf, {}, {}, {}};
    if (Status s = io::decode_meshopt(gltf, source.views); !s.ok()) return avatar_error(s.error().message);
    if (Status s = io::decode_draco(gltf, source); !s.ok()) return avatar_error(s.error().message);
    std::map<std::string, int> target_index;  // by name, lower case
    auto target_named = [&](const std::string& target_name) {
      const std::string key = ascii_lowercase(target_name);
      if (const auto found = target_index.find(key); found != target_index.end()) return found->second;
      model->targets.push_back({target_name, {}, {}});
      return target_index[key] = int(model->targets.size() - 1);
    };
    std::map<int, std::string> texture_files;  // by image
    std::map<std::filesystem::path, int> image_of_file;
    size_t triangles = 0;

    std::vector<int> mesh_nodes;
    const int scene = gltf.defaultScene >= 0 ? gltf.defaultScene : 0;
    if (!gltf.scenes.empty()) {
      std::function<void(int)> walk = [&](int n) {
        if (gltf.nodes.at(size_t(n)).mesh >= 0) mesh_nodes.push_back(n);
        for (int child : gltf.nodes[size_t(n)].children) walk(child);
      };
      for (int root : gltf.scenes.at(size_t(scene)).nodes) walk(root);
    } else {
      for (size_t n = 0; n < node_count; ++n)
        if (gltf.nodes[n].mesh >= 0) mesh_nodes.push_back(int(n));
    }
    for (int node_index : mesh_nodes) {
      const tinygltf::Node& node = gltf.nodes[size_t(node_index)];
      const tinygltf::Mesh& mesh = gltf.meshes.at(size_t(node.mesh));
      std::vector<std::string> names;
      if (mesh.extras.Has("targetNames"))
        for (const auto& n : io::to_json(mesh.extras.Get("targetNames"))) names.push_back(n.get<std::string>());
      // The skin's matrices at rest: global joint × inverse bind.
      std::vector<glm::mat4> skin_matrix, file_skin_matrix;  // file_: in the file's own rest
      std::vector<int> skin_joint;                           // the Mien joint of each skin joint
      if (node.skin >= 0) {
        const tinygltf::Skin& skin = gltf.skins.at(size_t(node.skin));
        std::vector<float> ibm;
        if (skin.inverseBindMatrices >= 0) {
          auto read = io::read_floats(source, skin.inverseBindMatrices, 16);
          if (!read.ok()) return avatar_error("skin " + std::to_string(node.skin) + ": " + read.error().message);
          ibm = *read;
        }
        for (size_t j = 0; j < skin.joints.size(); ++j) {
          glm::mat4 inverse(1.0f);
          if (ibm.size() >= 16 * (j + 1)) inverse = glm::make_mat4(&ibm[16 * j]);
          skin_matrix.push_back(in.global.at(size_t(skin.joints[j])) * inverse);
          file_skin_matrix.push_back(file_global.at(size_t(skin.joints[j])) * inverse);
          skin_joint.push_back(joint_for_node(skin.joints[j]));
        }
      }
      const glm::mat4 node_matrix = in.global[size_t(node_index)];
      const glm::mat4 file_node_matrix = file_global[size_t(node_index)];
      const int node_joint = joint_for_node(node_index);

      for (size_t p = 0; p < mesh.primitives.size(); ++p) {
        const tinygltf::Primitive& primitive = mesh.primitives[p];
        if (primitive.mode != TINYGLTF_MODE_TRIANGLES && primitive.mode != -1) continue;  // points, lines
        auto attribute = [&](const char* attribute_name) {
          const auto found = primitive.attributes.find(attribute_name);
          return found == primitive.attributes.end() ? -1 : found->second;
        };
        if (attribute("POSITION") < 0) continue;
        auto positions = io::read_floats(source, attribute("POSITION"), 3);
        if (!positions.ok()) return avatar_error(mesh.name + ": " + positions.error().message);
        const size_t count = positions->size() / 3;
        std::vector<float> uvs(count * 2, 0.0f), joints, weights;
        if (attribute("TEXCOORD_0") >= 0) {
          auto read = io::read_floats(source, attribute("TEXCOORD_0"), 2);
          if (!read.ok() || read->size() != count * 2) return avatar_error(mesh.name + ": bad TEXCOORD_0");
          uvs = *read;
        }
        std::vector<float> colors;  // empty: white
        if (attribute("COLOR_0") >= 0) {
          auto read = io::read_colors(source, attribute("COLOR_0"), count);
          if (!read.ok()) return avatar_error(mesh.name + ": " + read.error().message);
          colors = *read;
          model->vertex_colors.resize(model->rest_positions.size(), glm::vec3(1.0f));
        }
        if (!skin_matrix.empty() && attribute("JOINTS_0") >= 0 && attribute("WEIGHTS_0") >= 0) {
          auto j = io::read_floats(source, attribute("JOINTS_0"), 4);
          auto w = io::read_floats(source, attribute("WEIGHTS_0"), 4);
          if (!j.ok() || !w.ok() || j->size() != count * 4 || w->size() != count * 4)
            return avatar_error(mesh.name + ": bad JOINTS_0 or WEIGHTS_0");
          joints = *j;
          weights = *w;
        }
        std::vector<uint32_t> indices;
        if (primitive.indices >= 0) {
          auto read = io::read_indices(source, primitive.indices);
          if (!read.ok()) return avatar_error(mesh.name + ": " + read.error().message);
          indices = *read;
        } else {
          for (uint32_t i = 0; i < count; ++i) indices.push_back(i);
        }
        if (model->rest_positions.size() + count > limits.max_vertices)
          return avatar_error("more than " + std::to_string(limits.max_vertices) + " vertices");
        triangles += indices.size() / 3;
        if (triangles > limits.max_triangles)
          return avatar_error("more than " + std::to_string(limits.max_triangles) + " triangles");

        Surface surface;
        surface.first_vertex = uint32_t(model->rest_positions.size());
        surface.first_index = uint32_t(model->indices.size());
        surface.vertex_count = uint32_t(count);
        surface.name =
            (node.name.empty() ? mesh.name : node.name) + (mesh.primitives.size() > 1 ? "." + std::to_string(p) : "");
        if (primitive.material >= 0) {
          const tinygltf::Material& material = gltf.materials.at(size_t(primitive.material));
          const auto& factor = material.pbrMetallicRoughness.baseColorFactor;
          surface.material.name = material.name;
          surface.material.base_color = glm::vec3(float(factor.at(0)), float(factor.at(1)), float(factor.at(2)));
          surface.material.double_sided = material.doubleSided;
          surface.material.roughness = float(material.pbrMetallicRoughness.roughnessFactor);
          surface.material.specular_scale = 1.0f - 0.8f * surface.material.roughness;
          // A Mien file's own shading (its default head exported and uploaded again, say).
          if (material.extras.Has("mien"))
            io::read_shading_extras(io::to_json(material.extras.Get("mien")), surface.material);
          const int texture = material.pbrMetallicRoughness.baseColorTexture.index;
          if (texture >= 0) {
            const tinygltf::Texture& t = gltf.textures.at(size_t(texture));
            int image = t.source;
            if (const auto webp = t.extensions.find("EXT_texture_webp");
                webp != t.extensions.end() && webp->second.Has("source"))
              image = webp->second.Get("source").GetNumberAsInt();
            if (image >= 0) {
              if (!texture_files.count(image)) {
                const tinygltf::Image& img = gltf.images.at(size_t(image));
                if (texture_files.size() >= limits.max_textures)
                  return avatar_error("more than " + std::to_string(limits.max_textures) + " textures");
                if (img.image.empty()) return avatar_error("image " + std::to_string(image) + " has no data");
                std::string mime = img.mimeType;
                if (mime.empty() && img.image.size() > 12)
                  mime = img.image[0] == 0xFF                                                   ? "image/jpeg"
                         : std::string(img.image.begin() + 8, img.image.begin() + 12) == "WEBP" ? "image/webp"
                                                                                                : "image/png";
                std::filesystem::create_directories(texture_dir);
                const std::filesystem::path file =
                    texture_dir / ("texture-" + std::to_string(image) + extension_of(mime));
                std::ofstream out(file, std::ios::binary);
                out.write(reinterpret_cast<const char*>(img.image.data()), std::streamsize(img.image.size()));
                // The server's paths stay out of what a client is told.
                if (!out) return Error{"avatar: its texture could not be kept (the server's disk refused it)"};
                texture_files[image] = file.string();
                image_of_file[file] = image;
              }
              surface.material.texture = texture_files[image];  // base_color: the factor, for now
            }
          }
        }
        if (surface.material.name.empty()) surface.material.name = surface.name;

        // Each vertex at rest, in model space: skinned by its joints' rest matrices, or by its
        // node's; and the Mien joint (or blend of them) it follows.
        std::vector<glm::mat3> linear(count);
        for (size_t i = 0; i < count; ++i) {
          const glm::vec4 p0((*positions)[3 * i], (*positions)[3 * i + 1], (*positions)[3 * i + 2], 1.0f);
          glm::mat4 m(0.0f), file_m(0.0f);
          std::map<int, float> follow;
          if (!joints.empty()) {
            float total = 0;
            for (int k = 0; k < 4; ++k) {
              const float w = weights[4 * i + size_t(k)], joint = joints[4 * i + size_t(k)];
              if (!std::isfinite(w)) return avatar_error(mesh.name + ": a joint weight is not a number");
              if (!(w > 0)) continue;
              // Checked as a float: a negative or NaN index converted first is undefined (fuzzing).
              if (!(joint >= 0 && joint < float(skin_matrix.size())))
                return avatar_error(mesh.name + ": a joint index is out of range");
              const size_t j = size_t(joint);
              m += w * skin_matrix[j];
              file_m += w * file_skin_matrix[j];
              follow[skin_joint[j]] += w;
              total += w;
            }
            if (total <= 0) {
              m = node_matrix;
              file_m = file_node_matrix;
              follow = {{node_joint, 1.0f}};
            } else {
              m /= total;
              file_m /= total;
              for (auto& [j, w] : follow) w /= total;
            }
          } else {
            m = node_matrix;
            file_m = file_node_matrix;
            follow[node_joint] = 1.0f;
          }
          linear[i] = glm::mat3(m);
          const glm::vec3 at(m * p0);
          if (!std::isfinite(at.x) || !std::isfinite(at.y) || !std::isfinite(at.z) || std::abs(at.x) > 1e7f ||
              std::abs(at.y) > 1e7f || std::abs(at.z) > 1e7f)
            return avatar_error(mesh.name + ": a vertex lies at infinity or is not a number");
          model->rest_positions.push_back(at);
          if (relaxed) model->file_rest_positions.push_back(glm::vec3(file_m * p0));
          model->uvs.emplace_back(uvs[2 * i], uvs[2 * i + 1]);
          if (!colors.empty())
            model->vertex_colors.emplace_back(colors[3 * i], colors[3 * i + 1], colors[3 * i + 2]);
          else if (!model->vertex_colors.empty())
            model->vertex_colors.emplace_back(1.0f);
          glm::u8vec4 index(0);
          glm::vec4 weight(0.0f);
          int k = 0;
          // The four largest, renormalised.
          std::vector<std::pair<float, int>> ranked;
          for (const auto& [j, w] : follow) ranked.emplace_back(w, j);
          std::sort(ranked.rbegin(), ranked.rend());
          float kept = 0;
          for (const auto& [w, j] : ranked)
            if (k < 4) index[k] = uint8_t(j), weight[k++] = w, kept += w;
          model->joint_indices.push_back(index);
          model->joint_weights.push_back(weight / kept);
        }
        for (uint32_t index : indices) {
          if (index >= count) return avatar_error(mesh.name + ": an index is out of range");
          model->indices.push_back(surface.first_vertex + index);
        }
        surface.index_count = uint32_t(indices.size() - indices.size() % 3);
        model->indices.resize(surface.first_index + surface.index_count);

        // Morph targets by name; the deltas turned into model space like their vertices.
        for (size_t t = 0; t < primitive.targets.size(); ++t) {
          const auto found = primitive.targets[t].find("POSITION");
          if (found == primitive.targets[t].end()) continue;
          auto deltas = io::read_floats(source, found->second, 3);
          if (!deltas.ok() || deltas->size() != count * 3)
            return avatar_error(mesh.name + ": bad morph target " + std::to_string(t));
          std::vector<std::pair<int, double>> into;  // (target, weight)
          into.emplace_back(target_named(t < names.size() ? names[t] : mesh.name + "." + std::to_string(t)), 1.0);
          for (const auto& [expression, binds] : vrm_expressions)
            for (const auto& [bind_node, bind_index, bind_weight] : binds)
              if (gltf.nodes.at(size_t(bind_node)).mesh == node.mesh && bind_index == int(t))
                into.emplace_back(target_named(expression), bind_weight);
          for (const auto& [target, scale] : into) {
            MorphTarget& mt = model->targets[size_t(target)];
            for (size_t i = 0; i < count; ++i) {
              const glm::vec3 d =
                  float(scale) * (linear[i] * glm::vec3((*deltas)[3 * i], (*deltas)[3 * i + 1], (*deltas)[3 * i + 2]));
              if (d == glm::vec3(0.0f)) continue;
              if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z) || glm::length(d) > 1e7f)
                return avatar_error(mesh.name + ": a morph target moves a vertex to infinity");
              const uint32_t v = surface.first_vertex + uint32_t(i);
              if (!mt.vertices.empty() && mt.vertices.back() == v) {
                mt.deltas.back() += d;
              } else {
                mt.vertices.push_back(v);
                mt.deltas.push_back(d);
              }
            }
          }
        }
        model->surfaces.push_back(std::move(surface));
      }
    }
    if (model->rest_positions.empty()) return avatar_error("it has no triangle meshes");
    // Targets' vertices in order (a VRM expression may bind several meshes' targets).
    for (MorphTarget& t : model->targets) {
      std::map<uint32_t, glm::vec3> sorted;
      for (size_t k = 0; k < t.vertices.size(); ++k) sorted[t.vertices[k]] += t.deltas[k];
      t.vertices.clear();
      t.deltas.clear();
      for (const auto& [v, d] : sorted) t.vertices.push_back(v), t.deltas.push_back(d);
    }
    // One point of the surface split for UVs or materials: one normal (welded by position).
    {
      std::map<std::tuple<float, float, float>, uint32_t> first;
      model->normal_group.resize(model->rest_positions.size());
      for (uint32_t v = 0; v < model->rest_positions.size(); ++v) {
        const glm::vec3 p = model->rest_positions[v];
        model->normal_group[v] = first.emplace(std::tuple{p.x, p.y, p.z}, v).first->second;
      }
    }

    // Untextured modes draw a surface in one colour: its texture's, averaged over the texels its
    // vertices sit on (the rest of an atlas does not count), times the material's factor.
    {
      std::map<std::filesystem::path, Image> decoded;
      for (Surface& surface : model->surfaces) {
        if (surface.material.texture.empty() || surface.vertex_count == 0) continue;
        auto found = decoded.find(surface.material.texture);
        if (found == decoded.end()) {
          // Decoded from the file's own bytes (the copy on disk is for the renderer).
          const auto image = image_of_file.find(surface.material.texture);
          if (image == image_of_file.end()) return avatar_error("the texture of " + surface.name + " is missing");
          auto read = decode_image(gltf.images.at(size_t(image->second)).image);
          if (!read.ok()) return avatar_error("the texture of " + surface.name + ": " + read.error().message);
          if (read->width <= 0 || read->height <= 0)
            return avatar_error("the texture of " + surface.name + " is empty");
          if (size_t(read->width) * size_t(read->height) > limits.max_texture_pixels)
            return avatar_error("the texture of " + surface.name + " has " + std::to_string(read->width) + " × " +
                                std::to_string(read->height) + " pixels, more than the " +
                                std::to_string(limits.max_texture_pixels) + " allowed");
          found = decoded.emplace(surface.material.texture, std::move(read).value()).first;
        }
        const Image& texture = found->second;
        glm::dvec3 sum(0.0);
        for (uint32_t v = surface.first_vertex; v < surface.first_vertex + surface.vertex_count; ++v) {
          const glm::vec2 uv = model->uvs[v] - glm::floor(model->uvs[v]);  // glTF's default wrap: repeat
          const int x = std::clamp(int(uv.x * float(texture.width)), 0, texture.width - 1);
          const int y = std::clamp(int(uv.y * float(texture.height)), 0, texture.height - 1);
          const uint8_t* texel = texture.pixel(x, y);
          sum += glm::dvec3(texel[0], texel[1], texel[2]) / 255.0;
        }
        surface.material.base_color *= glm::vec3(sum / double(surface.vertex_count));
      }
    }

    // The rig: the reference's parameters, driving what this avatar has.
    const auto mapping = ArkitMapping::shared(reference);
    if (!mapping) return Error{"avatar: the reference model has no ARKit mapping"};
    auto target_of = [&](const std::string& target_name) {
      const auto found = target_index.find(ascii_lowercase(target_name));
      return found == target_index.end() || model->targets[size_t(found->second)].vertices.empty() ? -1 : found->second;
    };
    for (const Parameter& p : reference.parameters) {
      Parameter copy = p;
      copy.morphs.clear();
      copy.rotations.clear();
      model->parameters.push_back(std::move(copy));
    }
    auto drive = [&](const std::string& parameter, int target, std::vector<std::pair<double, double>> keys) {
      const int p = model->find_parameter(parameter);
      if (p < 0 || target < 0) return false;
      model->parameters[size_t(p)].morphs.push_back({target, std::move(keys)});
      return true;
    };
    std::set<std::string> used;
    for (size_t s = 0; s < kArkitShapeCount; ++s) {
      const int target = target_of(std::string(kArkitShapes[s]));
      if (target < 0) continue;
      for (const ArkitMapping::Driver& d : mapping->drivers_of(s))
        if (drive(reference.parameters[d.parameter].name, target, d.keys)) used.insert(std::string(kArkitShapes[s]));
    }
    auto has_driver = [&](const char* parameter) {
      const int p = model->find_parameter(parameter);
      return p >= 0 && !model->parameters[size_t(p)].morphs.empty();
    };
    // Without ARKit's shapes, the visemes and VRM's expressions stand in for the mouth and lids.
    struct Fallback {
      const char* parameter;
      const char* target;
      std::vector<std::pair<double, double>> keys;
    };
    const std::vector<Fallback> fallbacks = {
        {"jawangle", "viseme_aa", {{0, 0}, {25, 1}}},    {"jawangle", "vrm:aa", {{0, 0}, {25, 1}}},
        {"lipround", "viseme_O", {{0, 0}, {1, 1}}},      {"lipround", "vrm:oh", {{0, 0}, {1, 1}}},
        {"lipwidth", "viseme_U", {{-1, 1}, {0, 0}}},     {"lipwidth", "vrm:ou", {{-1, 1}, {0, 0}}},
        {"lipwidth", "viseme_I", {{0, 0}, {1, 1}}},      {"lipwidth", "vrm:ih", {{0, 0}, {1, 1}}},
        {"lippress", "viseme_PP", {{0, 0}, {1, 1}}},     {"liptuck", "viseme_FF", {{0, 0}, {1, 1}}},
        {"tongueout", "viseme_TH", {{0, 0}, {1, 1}}},    {"tongueup", "viseme_DD", {{0, 0}, {1, 1}}},
        {"smile", "vrm:happy", {{0, 0}, {1, 1}}},        {"smile", "vrm:sad", {{-1, 1}, {0, 0}}},
        {"eyelid", "vrm:blink", {{0, 1}, {1, 0}}},       {"eyebrow", "vrm:surprised", {{0, 0}, {1, 1}}},
        {"gazeheight", "vrm:lookup", {{0, 0}, {1, 1}}},  {"gazeheight", "vrm:lookdown", {{-1, 1}, {0, 0}}},
        {"gazewidth", "vrm:lookleft", {{0, 0}, {1, 1}}}, {"gazewidth", "vrm:lookright", {{-1, 1}, {0, 0}}},
    };
    std::set<std::string> before_fallbacks;
    for (const Parameter& p : model->parameters)
      if (!p.morphs.empty()) before_fallbacks.insert(p.name);
    for (const Fallback& f : fallbacks) {
      if (before_fallbacks.count(f.parameter)) continue;
      const bool gaze = std::string(f.parameter).rfind("gaze", 0) == 0;
      if (gaze && joint_of_role[kLeftEye] >= 0) continue;  // the eye bones turn instead
      if (drive(f.parameter, target_of(f.target), f.keys)) used.insert(f.target);
    }
    // Bones: the reference's drivers, on this avatar's joints of the same role.
    std::vector<std::string> bones_used;
    for (size_t p = 0; p < reference.parameters.size(); ++p)
      for (const RotationDriver& r : reference.parameters[p].rotations) {
        const std::string role = reference.joints[size_t(r.joint)].name;
        int joint = -1;
        for (int k = 0; k < kRoleCount; ++k)
          if (role == kRoleNames[k]) joint = joint_of_role[size_t(k)];
        // Without a neck bone the head takes the neck's share of each turn as well.
        if (role == "neck" && joint < 0) joint = joint_of_role[kHead];
        if (joint < 0) continue;
        // The jaw bone opens the mouth only when no shape does.
        if (role == "jaw" && has_driver("jawangle")) continue;
        RotationDriver copy = r;
        copy.joint = joint;
        auto& rotations = model->parameters[p].rotations;
        const auto same = std::find_if(rotations.begin(), rotations.end(), [&](const RotationDriver& d) {
          return d.joint == joint && d.axis == copy.axis;
        });
        if (same != rotations.end())
          same->degrees_per_unit += copy.degrees_per_unit;  // a neck's share folded into the head
        else
          rotations.push_back(copy);
        if (std::find(bones_used.begin(), bones_used.end(), role) == bones_used.end()) bones_used.push_back(role);
      }
    // Speech through the avatar's own viseme shapes (mien/animation/lipsync.hpp) when it has one for every
    // sound: a parameter per shape after the reference's, which speech alone moves.
    {
      size_t sounds = 0;
      for (const VisemeShape& v : kVisemeShapes)
        if (v.viseme != "sil" && target_of(std::string(v.shape)) >= 0) ++sounds;
      if (sounds == kVisemeShapes.size() - 1)
        for (const VisemeShape& v : kVisemeShapes) {
          Parameter p;
          p.name = v.shape;
          p.label = "Viseme " + std::string(v.viseme);
          p.group = "viseme";
          p.description = "speech: the weight of the avatar's own " + p.name + " shape";
          if (const int target = target_of(p.name); target >= 0) {
            p.morphs.push_back({target, {{0, 0}, {1, 1}}});
            used.insert(p.name);
          }
          model->parameters.push_back(std::move(p));
        }
    }
    if (used.empty() && bones_used.empty()) {
      std::string targets, bones;
      for (size_t t = 0; t < model->targets.size() && t < 12; ++t) targets += (t ? ", " : "") + model->targets[t].name;
      for (size_t n = 0, shown = 0; n < node_count && shown < 12; ++n)
        if (!gltf.nodes[n].name.empty() && gltf.nodes[n].mesh < 0) bones += (shown++ ? ", " : "") + gltf.nodes[n].name;
      return avatar_error(
          "no morph target or bone the rig knows: looked for ARKit's 52 blendshape names (jawOpen, eyeBlinkLeft, "
          "mouthSmileLeft, …), Oculus visemes (viseme_sil … viseme_U), VRM 1.0 expressions (aa, blink, happy, …) and "
          "head, jaw and eye bones (Head, Jaw, LeftEye, RightEye); found targets [" +
          targets + "] and nodes [" + bones + "]");
    }
    model->finalize();
    return std::shared_ptr<const FaceModel>(std::move(model));
  } catch (const std::exception& e) {
    return avatar_error(std::string("inconsistent glTF: ") + e.what());
  }
}

}  // namespace mien
