// The avatar reader (mien/io/avatar.hpp): any glb's meshes at rest as one FaceModel; the rig is
// derived from its morph target and bone names by avatar_rig.cpp.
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
#include "io/avatar_rig.hpp"
#include "io/gltf_accessors.hpp"
#include "io/gltf_compression.hpp"
#include "io/gltf_resources.hpp"
#include "io/gltf_value.hpp"
#include "mien/base/text.hpp"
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

// Whether a node's bone_key names the bone of `role`, by the names avatars give them.
bool role_matches(io::AvatarRole role, const std::string& key) {
  static const std::vector<std::vector<std::string>> names = {
      {"neck", "neck1", "neckbase"},
      {"head"},
      {"jaw", "jawroot", "lowerjaw", "jawbone"},
      {"lefteye", "eyel", "eyeleft", "lefteyeball", "leye", "faceeyeleft", "lefteye1", "lefteyebone"},
      {"righteye", "eyer", "eyeright", "righteyeball", "reye", "faceeyeright", "righteye1", "righteyebone"}};
  for (const std::string& n : names[size_t(role)])
    if (key == n) return true;
  return role == io::kLeftEye    ? key == "lefteyeball" || key == "leftfaceeye"
         : role == io::kRightEye ? key == "righteyeball" || key == "rightfaceeye"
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

// The avatar file read into a FaceModel, a step at a time; load_avatar says the order. Each step
// is an error (the reader's reason) or leaves what the next needs in the reader.
class AvatarReader {
 public:
  AvatarReader(const tinygltf::Model& gltf, const std::string& name, const std::filesystem::path& texture_dir,
               const AvatarLimits& limits)
      : gltf_(gltf), texture_dir_(texture_dir), limits_(limits), source_{gltf, {}, {}, {}} {
    model_ = std::make_shared<FaceModel>();
    model_->name = name;
    if (const auto vrm = gltf.extensions.find("VRMC_vrm"); vrm != gltf.extensions.end())
      vrm_ = io::to_json(vrm->second);
  }

  // The node tree and every node's rest transform.
  Status place_nodes();
  // The nodes of the neck, head, jaw and eyes: VRM 1.0's humanoid table when there is one, else
  // the names; and the model's joints for them.
  void find_bones();
  void add_joints();
  // Raised arms lowered (io/arm_pose.hpp): the rest the meshes are read in.
  void relax_arms();
  // Every triangle mesh of the scene, at rest, with its skin, material and morph targets.
  Status read_meshes();
  // The parts read merged: targets' vertices in order, one normal per point.
  void merge();
  // Untextured modes draw a surface in one colour: its texture's, averaged over the texels its
  // vertices sit on (the rest of an atlas does not count), times the material's factor.
  Status colour_from_textures();

  io::AvatarParts parts() const;
  std::shared_ptr<FaceModel> model() const { return model_; }

 private:
  // The skin's matrices at rest (global joint × inverse bind), in the relaxed rest and in the
  // file's own, and the Mien joint each skin joint moves with.
  struct SkinAtRest {
    std::vector<glm::mat4> matrix, file_matrix;
    std::vector<int> joint;
  };
  // One primitive's vertex attributes, as read.
  struct Attributes {
    std::vector<float> positions, uvs, colors, joints, weights;  // colors empty: white; joints empty: unskinned
    std::vector<uint32_t> indices;
  };

  // VRM 1.0's humanoid bone table, when the file has one.
  const json* vrm_human_bones() const {
    if (!vrm_ || !vrm_->contains("humanoid") || !(*vrm_)["humanoid"].contains("humanBones")) return nullptr;
    return &(*vrm_)["humanoid"]["humanBones"];
  }
  bool is_below(int node, int ancestor) const;
  int joint_for_node(int node) const;  // its nearest ancestor (or itself) that is one of the bones
  Status read_mesh_node(int node_index);
  Result<SkinAtRest> skin_at_rest(const tinygltf::Node& node) const;
  Result<Attributes> read_attributes(const tinygltf::Mesh& mesh, const tinygltf::Primitive& primitive,
                                     bool skinned) const;
  Status read_material(int material_index, Surface& surface);
  Result<std::string> keep_texture(int image);  // the file the image was written to
  Status add_morph_targets(const tinygltf::Node& node, const tinygltf::Mesh& mesh,
                           const std::vector<std::string>& names, const tinygltf::Primitive& primitive,
                           const Surface& surface, const std::vector<glm::mat3>& linear);
  int target_named(const std::string& target_name);
  Error mesh_error(const tinygltf::Mesh& mesh, const std::string& what) const {
    return avatar_error(mesh.name + ": " + what);
  }

  const tinygltf::Model& gltf_;
  const std::filesystem::path texture_dir_;
  const AvatarLimits& limits_;
  std::optional<json> vrm_;  // the VRMC_vrm extension, when there is one
  io::GltfSource source_;
  std::shared_ptr<FaceModel> model_;

  std::vector<int> parent_;                 // per node, −1 for roots
  std::vector<glm::mat4> global_;           // per node, at rest (arms relaxed)
  std::vector<glm::mat4> file_global_;      // per node, in the file's own rest
  std::array<int, io::kRoleCount> bone_{};  // the node of each role, −1 for none
  std::array<int, io::kRoleCount> joint_of_role_{};
  bool relaxed_ = false;  // whether the arms were lowered

  std::map<std::string, std::vector<std::tuple<int, int, double>>> vrm_expressions_;  // (node, target, weight)
  std::map<std::string, int> target_index_;                                           // by name, lower case
  std::map<int, std::string> texture_files_;                                          // by image
  std::map<std::filesystem::path, int> image_of_file_;
  size_t triangles_ = 0;
};

Status AvatarReader::place_nodes() {
  const size_t node_count = gltf_.nodes.size();
  parent_.assign(node_count, -1);
  for (size_t n = 0; n < node_count; ++n)
    for (int child : gltf_.nodes[n].children) {
      if (child < 0 || size_t(child) >= node_count || parent_[size_t(child)] >= 0)
        return avatar_error("the node tree is broken at node " + std::to_string(n));
      parent_[size_t(child)] = int(n);
    }
  global_.assign(node_count, glm::mat4(1.0f));
  std::vector<int> state(node_count, 0);  // 1 while being placed, 2 when placed
  std::function<void(size_t)> place = [&](size_t n) {
    if (state[n] == 2) return;
    if (state[n] == 1) throw std::runtime_error("the node tree has a cycle");
    state[n] = 1;
    const int up = parent_[n];
    if (up >= 0) place(size_t(up));
    global_[n] = (up >= 0 ? global_[size_t(up)] : glm::mat4(1.0f)) * local_matrix(gltf_.nodes[n]);
    state[n] = 2;
  };
  for (size_t n = 0; n < node_count; ++n) place(n);
  return {};
}

bool AvatarReader::is_below(int node, int ancestor) const {
  for (int n = node; n >= 0; n = parent_[size_t(n)])
    if (n == ancestor) return true;
  return false;
}

void AvatarReader::find_bones() {
  using namespace io;
  const int node_count = int(gltf_.nodes.size());
  bone_.fill(-1);
  if (const json* human = vrm_human_bones()) {
    const char* const keys[kRoleCount] = {"neck", "head", "jaw", "leftEye", "rightEye"};
    for (int r = 0; r < kRoleCount; ++r)
      if (human->contains(keys[r])) bone_[size_t(r)] = (*human)[keys[r]].value("node", -1);
  }
  for (int& b : bone_)
    if (b >= node_count) b = -1;  // a humanoid table naming a node the file lacks (found by fuzzing)
  for (int n = 0; n < node_count; ++n) {
    const std::string key = bone_key(gltf_.nodes[size_t(n)].name);
    for (int r = 0; r < kRoleCount; ++r)
      if (bone_[size_t(r)] < 0 && role_matches(AvatarRole(r), key)) bone_[size_t(r)] = n;
  }
  // A neck bone counts only above the head bone: the head turns on it.
  if (bone_[kNeck] >= 0 && (bone_[kHead] < 0 || !is_below(bone_[kHead], bone_[kNeck]) || bone_[kHead] == bone_[kNeck]))
    bone_[kNeck] = -1;
}

void AvatarReader::add_joints() {
  using namespace io;
  // A root (what follows no such bone stays still), the neck, the head, then jaw and eyes.
  joint_of_role_.fill(-1);
  model_->joints.push_back({"root", -1, glm::vec3(0.0f)});
  for (int r = 0; r < kRoleCount; ++r) {
    if (bone_[size_t(r)] < 0) continue;
    Joint joint;
    joint.name = kAvatarJointNames[r];
    joint.pivot = glm::vec3(global_[size_t(bone_[size_t(r)])][3]);
    joint.parent = r == kHead ? std::max(joint_of_role_[kNeck], 0)
                   : r != kNeck && joint_of_role_[kHead] >= 0 && is_below(bone_[size_t(r)], bone_[kHead])
                       ? joint_of_role_[kHead]
                       : 0;
    joint_of_role_[size_t(r)] = int(model_->joints.size());
    model_->joints.push_back(joint);
  }
}

int AvatarReader::joint_for_node(int node) const {
  using namespace io;
  for (int n = node; n >= 0; n = parent_[size_t(n)])
    for (int r : {kJaw, kLeftEye, kRightEye, kHead, kNeck})
      if (bone_[size_t(r)] == n) return joint_of_role_[size_t(r)];
  return 0;
}

void AvatarReader::relax_arms() {
  // Every vertex below a lowered arm is skinned by it; the file's own rest is kept for exports
  // that ask for it.
  file_global_ = global_;
  std::array<int, 2> vrm_arms = {-1, -1};
  if (const json* human = vrm_human_bones()) {
    if (human->contains("leftUpperArm")) vrm_arms[0] = (*human)["leftUpperArm"].value("node", -1);
    if (human->contains("rightUpperArm")) vrm_arms[1] = (*human)["rightUpperArm"].value("node", -1);
  }
  const size_t node_count = gltf_.nodes.size();
  std::vector<std::string> node_names(node_count), node_keys(node_count);
  for (size_t n = 0; n < node_count; ++n) {
    node_names[n] = gltf_.nodes[n].name;
    node_keys[n] = bone_key(gltf_.nodes[n].name);
  }
  model_->rest_pose = io::relax_arms(io::find_upper_arms(node_keys, vrm_arms), node_names, node_keys, parent_, global_);
  relaxed_ = !model_->rest_pose.empty();
}

Status AvatarReader::read_meshes() {
  // VRM 1.0 expressions: named blends of morph targets.
  const json* vrm = vrm_ ? &*vrm_ : nullptr;
  if (vrm && vrm->contains("expressions") && (*vrm)["expressions"].contains("preset"))
    for (const auto& [expression, body] : (*vrm)["expressions"]["preset"].items())
      for (const json& bind : body.value("morphTargetBinds", json::array()))
        vrm_expressions_["vrm:" + expression].emplace_back(bind.value("node", -1), bind.value("index", -1),
                                                           bind.value("weight", 1.0));
  if (Status s = io::decode_meshopt(gltf_, source_.views); !s.ok()) return avatar_error(s.error().message);
  if (Status s = io::decode_draco(gltf_, source_); !s.ok()) return avatar_error(s.error().message);

  // The default scene's mesh nodes in tree order; every mesh node when there is no scene.
  std::vector<int> mesh_nodes;
  if (!gltf_.scenes.empty()) {
    const int scene = gltf_.defaultScene >= 0 ? gltf_.defaultScene : 0;
    std::function<void(int)> walk = [&](int n) {
      if (gltf_.nodes.at(size_t(n)).mesh >= 0) mesh_nodes.push_back(n);
      for (int child : gltf_.nodes[size_t(n)].children) walk(child);
    };
    for (int root : gltf_.scenes.at(size_t(scene)).nodes) walk(root);
  } else {
    for (size_t n = 0; n < gltf_.nodes.size(); ++n)
      if (gltf_.nodes[n].mesh >= 0) mesh_nodes.push_back(int(n));
  }
  for (int node_index : mesh_nodes)
    if (Status s = read_mesh_node(node_index); !s.ok()) return s;
  if (model_->rest_positions.empty()) return avatar_error("it has no triangle meshes");
  return {};
}

Result<AvatarReader::SkinAtRest> AvatarReader::skin_at_rest(const tinygltf::Node& node) const {
  SkinAtRest at_rest;
  if (node.skin < 0) return at_rest;
  const tinygltf::Skin& skin = gltf_.skins.at(size_t(node.skin));
  std::vector<float> ibm;
  if (skin.inverseBindMatrices >= 0) {
    auto read = io::read_floats(source_, skin.inverseBindMatrices, 16);
    if (!read.ok()) return avatar_error("skin " + std::to_string(node.skin) + ": " + read.error().message);
    ibm = *read;
  }
  for (size_t j = 0; j < skin.joints.size(); ++j) {
    glm::mat4 inverse(1.0f);
    if (ibm.size() >= 16 * (j + 1)) inverse = glm::make_mat4(&ibm[16 * j]);
    at_rest.matrix.push_back(global_.at(size_t(skin.joints[j])) * inverse);
    at_rest.file_matrix.push_back(file_global_.at(size_t(skin.joints[j])) * inverse);
    at_rest.joint.push_back(joint_for_node(skin.joints[j]));
  }
  return at_rest;
}

Result<AvatarReader::Attributes> AvatarReader::read_attributes(const tinygltf::Mesh& mesh,
                                                               const tinygltf::Primitive& primitive,
                                                               bool skinned) const {
  auto attribute = [&](const char* attribute_name) {
    const auto found = primitive.attributes.find(attribute_name);
    return found == primitive.attributes.end() ? -1 : found->second;
  };
  Attributes a;
  auto positions = io::read_floats(source_, attribute("POSITION"), 3);
  if (!positions.ok()) return mesh_error(mesh, positions.error().message);
  a.positions = std::move(positions).value();
  const size_t count = a.positions.size() / 3;
  a.uvs.assign(count * 2, 0.0f);
  if (attribute("TEXCOORD_0") >= 0) {
    auto read = io::read_floats(source_, attribute("TEXCOORD_0"), 2);
    if (!read.ok() || read->size() != count * 2) return mesh_error(mesh, "bad TEXCOORD_0");
    a.uvs = *read;
  }
  if (attribute("COLOR_0") >= 0) {
    auto read = io::read_colors(source_, attribute("COLOR_0"), count);
    if (!read.ok()) return mesh_error(mesh, read.error().message);
    a.colors = *read;
  }
  if (skinned && attribute("JOINTS_0") >= 0 && attribute("WEIGHTS_0") >= 0) {
    auto j = io::read_floats(source_, attribute("JOINTS_0"), 4);
    auto w = io::read_floats(source_, attribute("WEIGHTS_0"), 4);
    if (!j.ok() || !w.ok() || j->size() != count * 4 || w->size() != count * 4)
      return mesh_error(mesh, "bad JOINTS_0 or WEIGHTS_0");
    a.joints = *j;
    a.weights = *w;
  }
  if (primitive.indices >= 0) {
    auto read = io::read_indices(source_, primitive.indices);
    if (!read.ok()) return mesh_error(mesh, read.error().message);
    a.indices = *read;
  } else {
    for (uint32_t i = 0; i < count; ++i) a.indices.push_back(i);
  }
  return a;
}

Status AvatarReader::read_mesh_node(int node_index) {
  const tinygltf::Node& node = gltf_.nodes[size_t(node_index)];
  const tinygltf::Mesh& mesh = gltf_.meshes.at(size_t(node.mesh));
  std::vector<std::string> target_names;
  if (mesh.extras.Has("targetNames"))
    for (const auto& n : io::to_json(mesh.extras.Get("targetNames"))) target_names.push_back(n.get<std::string>());
  auto skin = skin_at_rest(node);
  if (!skin.ok()) return skin.error();
  const glm::mat4 node_matrix = global_[size_t(node_index)];
  const glm::mat4 file_node_matrix = file_global_[size_t(node_index)];
  const int node_joint = joint_for_node(node_index);
  FaceModel& model = *model_;

  for (size_t p = 0; p < mesh.primitives.size(); ++p) {
    const tinygltf::Primitive& primitive = mesh.primitives[p];
    if (primitive.mode != TINYGLTF_MODE_TRIANGLES && primitive.mode != -1) continue;  // points, lines
    if (const auto p = primitive.attributes.find("POSITION"); p == primitive.attributes.end() || p->second < 0)
      continue;
    auto read = read_attributes(mesh, primitive, !skin->matrix.empty());
    if (!read.ok()) return read.error();
    const Attributes& a = *read;
    const size_t count = a.positions.size() / 3;
    if (model.rest_positions.size() + count > limits_.max_vertices)
      return avatar_error("more than " + std::to_string(limits_.max_vertices) + " vertices");
    triangles_ += a.indices.size() / 3;
    if (triangles_ > limits_.max_triangles)
      return avatar_error("more than " + std::to_string(limits_.max_triangles) + " triangles");

    Surface surface;
    surface.first_vertex = uint32_t(model.rest_positions.size());
    surface.first_index = uint32_t(model.indices.size());
    surface.vertex_count = uint32_t(count);
    surface.name =
        (node.name.empty() ? mesh.name : node.name) + (mesh.primitives.size() > 1 ? "." + std::to_string(p) : "");
    if (Status s = read_material(primitive.material, surface); !s.ok()) return s;
    if (!a.colors.empty()) model.vertex_colors.resize(model.rest_positions.size(), glm::vec3(1.0f));

    // Each vertex at rest, in model space: skinned by its joints' rest matrices, or by its
    // node's; and the Mien joint (or blend of them) it follows.
    std::vector<glm::mat3> linear(count);
    for (size_t i = 0; i < count; ++i) {
      const glm::vec4 p0(a.positions[3 * i], a.positions[3 * i + 1], a.positions[3 * i + 2], 1.0f);
      glm::mat4 m(0.0f), file_m(0.0f);
      std::map<int, float> follow;
      if (!a.joints.empty()) {
        float total = 0;
        for (int k = 0; k < 4; ++k) {
          const float w = a.weights[4 * i + size_t(k)], joint = a.joints[4 * i + size_t(k)];
          if (!std::isfinite(w)) return mesh_error(mesh, "a joint weight is not a number");
          if (!(w > 0)) continue;
          // Checked as a float: a negative or NaN index converted first is undefined (fuzzing).
          if (!(joint >= 0 && joint < float(skin->matrix.size())))
            return mesh_error(mesh, "a joint index is out of range");
          const size_t j = size_t(joint);
          m += w * skin->matrix[j];
          file_m += w * skin->file_matrix[j];
          follow[skin->joint[j]] += w;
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
        return mesh_error(mesh, "a vertex lies at infinity or is not a number");
      model.rest_positions.push_back(at);
      if (relaxed_) model.file_rest_positions.push_back(glm::vec3(file_m * p0));
      model.uvs.emplace_back(a.uvs[2 * i], a.uvs[2 * i + 1]);
      if (!a.colors.empty())
        model.vertex_colors.emplace_back(a.colors[3 * i], a.colors[3 * i + 1], a.colors[3 * i + 2]);
      else if (!model.vertex_colors.empty())
        model.vertex_colors.emplace_back(1.0f);
      // The four largest, renormalised.
      glm::u8vec4 index(0);
      glm::vec4 weight(0.0f);
      int k = 0;
      std::vector<std::pair<float, int>> ranked;
      for (const auto& [j, w] : follow) ranked.emplace_back(w, j);
      std::sort(ranked.rbegin(), ranked.rend());
      float kept = 0;
      for (const auto& [w, j] : ranked)
        if (k < 4) index[k] = uint8_t(j), weight[k++] = w, kept += w;
      model.joint_indices.push_back(index);
      model.joint_weights.push_back(weight / kept);
    }
    for (uint32_t index : a.indices) {
      if (index >= count) return mesh_error(mesh, "an index is out of range");
      model.indices.push_back(surface.first_vertex + index);
    }
    surface.index_count = uint32_t(a.indices.size() - a.indices.size() % 3);
    model.indices.resize(surface.first_index + surface.index_count);
    if (Status s = add_morph_targets(node, mesh, target_names, primitive, surface, linear); !s.ok()) return s;
    model.surfaces.push_back(std::move(surface));
  }
  return {};
}

Status AvatarReader::read_material(int material_index, Surface& surface) {
  if (material_index >= 0) {
    const tinygltf::Material& material = gltf_.materials.at(size_t(material_index));
    const auto& factor = material.pbrMetallicRoughness.baseColorFactor;
    surface.material.name = material.name;
    surface.material.base_color = glm::vec3(float(factor.at(0)), float(factor.at(1)), float(factor.at(2)));
    surface.material.double_sided = material.doubleSided;
    surface.material.roughness = float(material.pbrMetallicRoughness.roughnessFactor);
    surface.material.specular_scale = 1.0f - 0.8f * surface.material.roughness;
    // A Mien file's own shading (its default head exported and uploaded again, say).
    if (material.extras.Has("mien"))
      io::read_shading_extras(io::to_json(material.extras.Get("mien")), surface.material);
    if (const int texture = material.pbrMetallicRoughness.baseColorTexture.index; texture >= 0) {
      const tinygltf::Texture& t = gltf_.textures.at(size_t(texture));
      int image = t.source;
      if (const auto webp = t.extensions.find("EXT_texture_webp");
          webp != t.extensions.end() && webp->second.Has("source"))
        image = webp->second.Get("source").GetNumberAsInt();
      if (image >= 0) {
        auto file = keep_texture(image);
        if (!file.ok()) return file.error();
        surface.material.texture = *file;  // base_color: the factor, for now (colour_from_textures)
      }
    }
  }
  if (surface.material.name.empty()) surface.material.name = surface.name;
  return {};
}

Result<std::string> AvatarReader::keep_texture(int image) {
  if (const auto kept = texture_files_.find(image); kept != texture_files_.end()) return kept->second;
  const tinygltf::Image& img = gltf_.images.at(size_t(image));
  if (texture_files_.size() >= limits_.max_textures)
    return avatar_error("more than " + std::to_string(limits_.max_textures) + " textures");
  if (img.image.empty()) return avatar_error("image " + std::to_string(image) + " has no data");
  std::string mime = img.mimeType;
  if (mime.empty() && img.image.size() > 12)
    mime = img.image[0] == 0xFF                                                   ? "image/jpeg"
           : std::string(img.image.begin() + 8, img.image.begin() + 12) == "WEBP" ? "image/webp"
                                                                                  : "image/png";
  std::filesystem::create_directories(texture_dir_);
  const std::filesystem::path file = texture_dir_ / ("texture-" + std::to_string(image) + extension_of(mime));
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(img.image.data()), std::streamsize(img.image.size()));
  // The server's paths stay out of what a client is told.
  if (!out) return Error{"avatar: its texture could not be kept (the server's disk refused it)"};
  texture_files_[image] = file.string();
  image_of_file_[file] = image;
  return file.string();
}

int AvatarReader::target_named(const std::string& target_name) {
  const std::string key = ascii_lowercase(target_name);
  if (const auto found = target_index_.find(key); found != target_index_.end()) return found->second;
  model_->targets.push_back({target_name, {}, {}});
  return target_index_[key] = int(model_->targets.size() - 1);
}

Status AvatarReader::add_morph_targets(const tinygltf::Node& node, const tinygltf::Mesh& mesh,
                                       const std::vector<std::string>& names, const tinygltf::Primitive& primitive,
                                       const Surface& surface, const std::vector<glm::mat3>& linear) {
  // Morph targets by name (`names`: the mesh's targetNames; one name across meshes is one
  // target), and into the VRM expressions that bind them; the deltas turned into model space
  // like their vertices.
  const size_t count = surface.vertex_count;
  for (size_t t = 0; t < primitive.targets.size(); ++t) {
    const auto found = primitive.targets[t].find("POSITION");
    if (found == primitive.targets[t].end()) continue;
    auto deltas = io::read_floats(source_, found->second, 3);
    if (!deltas.ok() || deltas->size() != count * 3) return mesh_error(mesh, "bad morph target " + std::to_string(t));
    std::vector<std::pair<int, double>> into;  // (target, weight)
    into.emplace_back(target_named(t < names.size() ? names[t] : mesh.name + "." + std::to_string(t)), 1.0);
    for (const auto& [expression, binds] : vrm_expressions_)
      for (const auto& [bind_node, bind_index, bind_weight] : binds)
        if (gltf_.nodes.at(size_t(bind_node)).mesh == node.mesh && bind_index == int(t))
          into.emplace_back(target_named(expression), bind_weight);
    for (const auto& [target, scale] : into) {
      MorphTarget& mt = model_->targets[size_t(target)];
      for (size_t i = 0; i < count; ++i) {
        const glm::vec3 d =
            float(scale) * (linear[i] * glm::vec3((*deltas)[3 * i], (*deltas)[3 * i + 1], (*deltas)[3 * i + 2]));
        if (d == glm::vec3(0.0f)) continue;
        if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z) || glm::length(d) > 1e7f)
          return mesh_error(mesh, "a morph target moves a vertex to infinity");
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
  return {};
}

void AvatarReader::merge() {
  // Targets' vertices in order (a VRM expression may bind several meshes' targets).
  for (MorphTarget& t : model_->targets) {
    std::map<uint32_t, glm::vec3> sorted;
    for (size_t k = 0; k < t.vertices.size(); ++k) sorted[t.vertices[k]] += t.deltas[k];
    t.vertices.clear();
    t.deltas.clear();
    for (const auto& [v, d] : sorted) t.vertices.push_back(v), t.deltas.push_back(d);
  }
  // One point of the surface split for UVs or materials: one normal (welded by position).
  std::map<std::tuple<float, float, float>, uint32_t> first;
  model_->normal_group.resize(model_->rest_positions.size());
  for (uint32_t v = 0; v < model_->rest_positions.size(); ++v) {
    const glm::vec3 p = model_->rest_positions[v];
    model_->normal_group[v] = first.emplace(std::tuple{p.x, p.y, p.z}, v).first->second;
  }
}

Status AvatarReader::colour_from_textures() {
  std::map<std::filesystem::path, Image> decoded;
  for (Surface& surface : model_->surfaces) {
    if (surface.material.texture.empty() || surface.vertex_count == 0) continue;
    auto found = decoded.find(surface.material.texture);
    if (found == decoded.end()) {
      // Decoded from the file's own bytes (the copy on disk is for the renderer).
      const auto image = image_of_file_.find(surface.material.texture);
      if (image == image_of_file_.end()) return avatar_error("the texture of " + surface.name + " is missing");
      auto read = decode_image(gltf_.images.at(size_t(image->second)).image);
      if (!read.ok()) return avatar_error("the texture of " + surface.name + ": " + read.error().message);
      if (read->width <= 0 || read->height <= 0) return avatar_error("the texture of " + surface.name + " is empty");
      if (size_t(read->width) * size_t(read->height) > limits_.max_texture_pixels)
        return avatar_error("the texture of " + surface.name + " has " + std::to_string(read->width) + " × " +
                            std::to_string(read->height) + " pixels, more than the " +
                            std::to_string(limits_.max_texture_pixels) + " allowed");
      found = decoded.emplace(surface.material.texture, std::move(read).value()).first;
    }
    const Image& texture = found->second;
    glm::dvec3 sum(0.0);
    for (uint32_t v = surface.first_vertex; v < surface.first_vertex + surface.vertex_count; ++v) {
      const glm::vec2 uv = model_->uvs[v] - glm::floor(model_->uvs[v]);  // glTF's default wrap: repeat
      const int x = std::clamp(int(uv.x * float(texture.width)), 0, texture.width - 1);
      const int y = std::clamp(int(uv.y * float(texture.height)), 0, texture.height - 1);
      const uint8_t* texel = texture.pixel(x, y);
      sum += glm::dvec3(texel[0], texel[1], texel[2]) / 255.0;
    }
    surface.material.base_color *= glm::vec3(sum / double(surface.vertex_count));
  }
  return {};
}

io::AvatarParts AvatarReader::parts() const {
  io::AvatarParts parts;
  parts.joint_of_role = joint_of_role_;
  parts.target_by_name = target_index_;
  for (const tinygltf::Node& n : gltf_.nodes)
    if (!n.name.empty() && n.mesh < 0) parts.bone_names.push_back(n.name);
  return parts;
}

// The file parsed by tinygltf, its images left encoded; or the reason it could not be.
Result<tinygltf::Model> parse_avatar_file(std::string_view file, bool binary, std::span<const uint8_t> glb,
                                          const io::ResourceFolder& resources,
                                          const std::filesystem::path& resource_folder) {
  tinygltf::Model gltf;
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks(io::confined_file_access(resources));
  // Images stay encoded: their bytes are written out as they are.
  loader.SetImageLoader(
      [](tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes, int size,
         void*) {
        image->image.assign(bytes, bytes + size);
        return true;
      },
      nullptr);
  std::string error, warning;
  bool loaded = false;
  if (binary) {
    auto readable = io::readable_by_tinygltf(glb);
    if (!readable.ok()) return avatar_error(readable.error().message);
    loaded = loader.LoadBinaryFromMemory(&gltf, &error, &warning, readable->data(), unsigned(readable->size()),
                                         resource_folder.string());
  } else {
    loaded = loader.LoadASCIIFromString(&gltf, &error, &warning, file.data(), unsigned(file.size()),
                                        resource_folder.string());
  }
  if (!loaded) return avatar_error(error.empty() ? "tinygltf could not read it" : error);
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
  return gltf;
}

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
  auto gltf = parse_avatar_file(file, binary, glb, resources, resource_folder);
  if (!gltf.ok()) return gltf.error();

  try {
    AvatarReader reader(*gltf, name, texture_dir, limits);
    if (Status s = reader.place_nodes(); !s.ok()) return s.error();
    reader.find_bones();
    reader.add_joints();
    reader.relax_arms();
    if (Status s = reader.read_meshes(); !s.ok()) return s.error();
    reader.merge();
    if (Status s = reader.colour_from_textures(); !s.ok()) return s.error();
    const std::shared_ptr<FaceModel> model = reader.model();
    if (Status s = io::derive_avatar_rig(*model, reference, reader.parts()); !s.ok()) return s.error();
    model->finalize();
    return std::shared_ptr<const FaceModel>(model);
  } catch (const std::exception& e) {
    return avatar_error(std::string("inconsistent glTF: ") + e.what());
  }
}

}  // namespace mien
