// The immutable face: rest geometry of every surface, its morph targets, its joints and skin
// weights, and the parameter rig that maps named parameters to both. Loaded once from a glTF 2.0
// asset and shared (read-only) by every session and thread.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <typeindex>
#include <utility>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "mien/base/error.hpp"
#include "mien/base/file_io.hpp"
#include "mien/model/deform_plan.hpp"
#include "mien/model/framing.hpp"

namespace mien {

// Joints are few (head, jaw, two eyes); a fixed bound keeps deformation allocation-free.
inline constexpr int kMaxJoints = 8;
// glTF skins carry four influences per vertex (JOINTS_0 / WEIGHTS_0).
inline constexpr int kInfluencesPerVertex = 4;

// A parameter value is mapped to a morph target weight by a piecewise-linear curve through
// `keys` (value, weight), held flat outside them: Parke's extreme positions with optional
// in-between shapes.
struct MorphDriver {
  int target = -1;
  std::vector<std::pair<double, double>> keys;

  double weight_at(double value) const;
};

// A parameter value turns a joint about `axis` (unit, in the joint's rest frame) by
// value × degrees_per_unit degrees.
struct RotationDriver {
  int joint = -1;
  glm::vec3 axis{1.0f, 0.0f, 0.0f};
  double degrees_per_unit = 1.0;
};

struct Parameter {
  std::string name;
  std::string label;
  std::string group;
  std::string unit;
  std::string description;
  double min = 0.0;
  double max = 1.0;
  double default_value = 0.0;
  std::vector<MorphDriver> morphs;
  std::vector<RotationDriver> rotations;
};

// Joints are listed parents first. A joint's rotation is the product of its drivers' rotations
// in parameter-table order, about its pivot.
struct Joint {
  std::string name;
  int parent = -1;
  glm::vec3 pivot{0.0f};  // rest position, model space
};

// Sparse position deltas over the model's global vertex array.
struct MorphTarget {
  std::string name;
  std::vector<uint32_t> vertices;
  std::vector<glm::vec3> deltas;
};

struct Material {
  std::string name;
  glm::vec3 base_color{0.8f};
  std::filesystem::path texture;  // empty: untextured
  // Skin-toned surfaces follow the scene's diffuse colour (scaled by base_color / skin colour).
  bool skin_tinted = false;
  float specular_scale = 1.0f;
  float roughness = 1.0f;  // glTF pbrMetallicRoughness.roughnessFactor, kept for exports
  // glTF doubleSided: drawn from both sides. Otherwise back faces are culled (the mesh is wound
  // counter-clockwise seen from outside).
  bool double_sided = false;
  // How far light wraps past the terminator, per colour channel (extras.mien.wrap; 0: Lambert):
  // skin's light scattered under the surface, red furthest, softens and warms its shadow edge.
  glm::vec3 wrap{0.0f};
  float gloss = 1.0f;  // times the scene's shininess (extras.mien.gloss): a wet surface's sharp highlight
  // 0..1 (extras.mien.anisotropy): how much of the highlight runs across strands that follow the
  // texture's v direction (Kajiya and Kay's hair highlight) rather than round a point.
  float anisotropy = 0.0f;
};

// A turn the reader gave a bone of the file at rest: an avatar's upper arm left raised (T- or
// A-pose) lowered to hang at its side. The file's own rest is kept beside (file_rest_positions).
struct RestRotation {
  std::string bone;   // the file's node name
  glm::vec3 axis{0};  // model space, through the bone's joint
  float degrees = 0.0f;
  float from_vertical = 0.0f, to_vertical = 0.0f;  // the arm's angle from hanging straight down
};

// One glTF primitive: a contiguous range of the global vertex and index arrays.
struct Surface {
  std::string name;
  Material material;
  uint32_t first_vertex = 0;
  uint32_t vertex_count = 0;
  uint32_t first_index = 0;
  uint32_t index_count = 0;
};

// What the layers above the model derive from it once (the speech rig, the ARKit mapping) and
// keep with it, so it is freed with the model and never taken for another model's: caches keyed
// by a model's address grew by one entry per model and could hand a new model, made where a freed
// one was, the old one's data. A copy of a model starts with none.
class DerivedData {
 public:
  DerivedData() = default;
  DerivedData(const DerivedData&) {}
  DerivedData& operator=(const DerivedData&) { return *this; }

  // The T kept, else make()'s (a null result is kept too: it failed once and would again).
  // make() runs without the lock, so it may ask for other derived data of the same model.
  template <class T>
  std::shared_ptr<const T> get(const std::function<std::shared_ptr<const T>()>& make) const {
    {
      std::lock_guard lock(mutex_);
      if (const auto found = items_.find(typeid(T)); found != items_.end())
        return std::static_pointer_cast<const T>(found->second);
    }
    std::shared_ptr<const T> made = make();
    std::lock_guard lock(mutex_);
    const auto [at, added] = items_.emplace(typeid(T), made);
    return std::static_pointer_cast<const T>(at->second);  // the first made, if two raced
  }

 private:
  mutable std::mutex mutex_;
  mutable std::map<std::type_index, std::shared_ptr<const void>> items_;
};

struct FaceModel {
  std::string name;
  std::vector<glm::vec3> rest_positions;
  std::vector<glm::vec3> rest_normals;
  std::vector<glm::vec2> uvs;
  // glTF COLOR_0, which multiplies the base colour (the default head's: its baked ambient
  // occlusion); empty when no primitive has one, white for the vertices of those that do not.
  std::vector<glm::vec3> vertex_colors;
  // What the reader changed of the file's rest pose (an avatar's raised arms lowered), and the
  // rest positions as the file has them; both empty when it changed nothing.
  std::vector<RestRotation> rest_pose;
  std::vector<glm::vec3> file_rest_positions;
  std::vector<uint32_t> indices;  // triangles, global vertex numbers
  // Vertices that are one point of the surface (split only for UVs or materials) share a
  // normal group, so smooth shading has no seams; each group is named by its lowest vertex.
  std::vector<uint32_t> normal_group;
  std::vector<glm::u8vec4> joint_indices;
  std::vector<glm::vec4> joint_weights;
  std::vector<Surface> surfaces;
  std::vector<MorphTarget> targets;
  std::vector<Joint> joints;
  std::vector<Parameter> parameters;
  glm::vec3 skin_color{0.8f};

  // Derived by finalize(): what deformation precomputes (mien/model/deform_plan.hpp).
  DeformPlan plan;
  glm::vec3 bounds_min{0.0f};
  glm::vec3 bounds_max{0.0f};
  // What a camera frames, per Framing (finalize() derives them from the rig):
  // - bust: the vertices that the outermost turning joint (the neck or head) and the joints
  //   below it carry with at least half their weight; every vertex when nothing turns. What
  //   stays still (the default bust's shoulders, a full-body avatar's body) is left out, so the
  //   head and neck fill the picture and the rest goes on past its bottom edge;
  // - head: the same for the head joint (the innermost turning joint that carries other
  //   turning joints, such as the jaw and the eyes), so the neck is left out;
  // - face: the head's vertices that the expressions move: those a morph target moves and
  //   those the joints below the head (the jaw, the eyes) carry. Brows to chin.
  std::array<FramedRegion, 3> framings;
  const FramedRegion& framed(Framing framing) const { return framings[size_t(framing)]; }
  DerivedData derived;

  static Result<std::shared_ptr<const FaceModel>> load(const std::filesystem::path& gltf_file);
  // The same from the file's text; `gltf_file` names it in errors and its folder holds the
  // buffers and textures the text refers to.
  static Result<std::shared_ptr<const FaceModel>> parse(std::string_view gltf_text,
                                                        const std::filesystem::path& gltf_file);

  size_t vertex_count() const { return rest_positions.size(); }
  size_t triangle_count() const { return indices.size() / 3; }
  int find_parameter(std::string_view parameter_name) const;  // -1 when unknown
  int find_surface(std::string_view surface_name) const;      // -1 when unknown
  int find_joint(std::string_view joint_name) const;          // -1 when unknown

  // The rig's turning joints. turned_joints: per joint, whether a parameter turns it.
  // joint_below: whether joint `j` hangs below `ancestor` (not counting itself).
  // head_turning_parameters: the parameters that turn an outermost turned joint (the neck, or
  // the head of a rig without one), so the whole head, not the jaw or an eye that rides on it;
  // in parameter order.
  std::vector<bool> turned_joints() const;
  bool joint_below(size_t j, size_t ancestor) const;
  std::vector<size_t> head_turning_parameters() const;

  // Derives normal groups, rest normals, bounds and the deformation plan from the geometry and
  // the rig; loaders call it last.
  void finalize();

 private:
  void derive_framings();
};

std::filesystem::path default_face_path();

}  // namespace mien
