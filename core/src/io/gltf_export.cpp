// The glTF 2.0 exporter (mien/io/gltf_export.hpp): a FaceModel and an animation as a .glb, written
// with tinygltf. The rig also goes into the asset's extras, as the default face stores it, so
// the file is a Mien model as well as a glTF scene.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <tiny_gltf.h>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>

#include "io/gltf_builder.hpp"
#include "io/gltf_value.hpp"
#include "mien/io/gltf_export.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/rig.hpp"
#include "mien/model/rig_table.hpp"

namespace mien {
namespace {

using io::GltfBuilder;
using nlohmann::json;

// Normal deltas below this (a ten-thousandth of a unit normal) are not stored.
constexpr float kMinNormalDelta = 1e-4f;

// ---- the mesh ---------------------------------------------------------------------------------

std::string mime_of(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".webp") return "image/webp";
  return "image/png";
}

Result<std::vector<unsigned char>> read_texture(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Error{"cannot read the texture " + file.string()};
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) return Error{"the texture " + file.string() + " is empty"};
  return bytes;
}

// The rig as the default face stores it in its extras (docs/model.md), so that an export is
// also a Mien model.
json rig_json(const FaceModel& model) {
  json parameters = json::array();
  for (const Parameter& p : model.parameters) {
    json out = {{"name", p.name}, {"label", p.label}, {"group", p.group},           {"unit", p.unit},
                {"min", p.min},   {"max", p.max},     {"default", p.default_value}, {"description", p.description}};
    for (const MorphDriver& d : p.morphs) out["morphs"].push_back(morph_driver_json(model, d));
    for (const RotationDriver& r : p.rotations) out["rotations"].push_back(rotation_driver_json(model, r));
    parameters.push_back(std::move(out));
  }
  json rig = {{"format", "mien-rig"}, {"version", 1}, {"parameters", parameters}};
  for (const Surface& s : model.surfaces)
    if (s.material.base_color == model.skin_color && s.material.skin_tinted) {
      rig["skin_surface"] = s.name;
      break;
    }
  return rig;
}

Status add_mesh(GltfBuilder& b, const FaceModel& model, const std::vector<float>& pose_weights) {
  tinygltf::Model& gltf = b.gltf;
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  gltf.samplers.push_back(sampler);
  std::map<std::filesystem::path, int> textures;
  auto texture_index = [&](const std::filesystem::path& file) -> Result<int> {
    if (const auto found = textures.find(file); found != textures.end()) return found->second;
    auto bytes = read_texture(file);
    if (!bytes.ok()) return bytes.error();
    tinygltf::Image image;
    image.name = file.stem().string();
    image.mimeType = mime_of(file);
    image.bufferView = b.view(bytes->data(), bytes->size());
    gltf.images.push_back(image);
    tinygltf::Texture texture;
    texture.source = int(gltf.images.size() - 1);
    texture.sampler = 0;
    if (image.mimeType == "image/webp") {
      // EXT_texture_webp names the WebP image; a viewer without it has no fallback here.
      texture.source = -1;
      tinygltf::Value::Object ext{{"source", tinygltf::Value(int(gltf.images.size() - 1))}};
      texture.extensions["EXT_texture_webp"] = tinygltf::Value(ext);
    }
    gltf.textures.push_back(texture);
    return textures[file] = int(gltf.textures.size() - 1);
  };

  // Each morph target's normal deltas: the area-weighted normals of the rest pose plus the whole
  // target, less the rest normals, so engines shade a morphed face as Mien does.
  std::vector<std::vector<glm::vec3>> normal_deltas(model.targets.size());
  {
    std::vector<glm::vec3> positions, normals(model.vertex_count());
    for (size_t t = 0; t < model.targets.size(); ++t) {
      positions = model.rest_positions;
      const MorphTarget& target = model.targets[t];
      for (size_t k = 0; k < target.vertices.size(); ++k) positions[target.vertices[k]] += target.deltas[k];
      compute_normals_into(model, positions, normals);
      normal_deltas[t].resize(model.vertex_count());
      for (size_t v = 0; v < model.vertex_count(); ++v) normal_deltas[t][v] = normals[v] - model.rest_normals[v];
    }
  }
  std::vector<std::vector<glm::vec3>> position_deltas(model.targets.size(),
                                                      std::vector<glm::vec3>(model.vertex_count(), glm::vec3(0.0f)));
  for (size_t t = 0; t < model.targets.size(); ++t)
    for (size_t k = 0; k < model.targets[t].vertices.size(); ++k)
      position_deltas[t][model.targets[t].vertices[k]] = model.targets[t].deltas[k];

  tinygltf::Mesh mesh;
  mesh.name = model.name.empty() ? "head" : model.name;
  for (const Surface& surface : model.surfaces) {
    const uint32_t first = surface.first_vertex, count = surface.vertex_count;
    auto slice3 = [&](const std::vector<glm::vec3>& all) {
      std::vector<float> out;
      out.reserve(3 * count);
      for (uint32_t v = first; v < first + count; ++v) out.insert(out.end(), {all[v].x, all[v].y, all[v].z});
      return out;
    };
    tinygltf::Primitive primitive;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    primitive.attributes["POSITION"] =
        b.floats(slice3(model.rest_positions), 3, TINYGLTF_TYPE_VEC3, true, TINYGLTF_TARGET_ARRAY_BUFFER);
    primitive.attributes["NORMAL"] =
        b.floats(slice3(model.rest_normals), 3, TINYGLTF_TYPE_VEC3, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    if (model.uvs.size() == model.vertex_count()) {
      std::vector<float> uvs;
      for (uint32_t v = first; v < first + count; ++v) uvs.insert(uvs.end(), {model.uvs[v].x, model.uvs[v].y});
      primitive.attributes["TEXCOORD_0"] = b.floats(uvs, 2, TINYGLTF_TYPE_VEC2, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    if (model.vertex_colors.size() == model.vertex_count())  // the default head's baked occlusion
      primitive.attributes["COLOR_0"] =
          b.floats(slice3(model.vertex_colors), 3, TINYGLTF_TYPE_VEC3, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    if (!model.joints.empty()) {
      std::vector<uint8_t> joints;
      std::vector<float> weights;
      for (uint32_t v = first; v < first + count; ++v) {
        const glm::u8vec4 j = model.joint_indices[v];
        const glm::vec4 w = model.joint_weights[v];
        for (int i = 0; i < kInfluencesPerVertex; ++i) {
          // An unused influence names joint 0 with weight 0, as the validator asks.
          joints.push_back(w[i] != 0.0f ? j[i] : 0);
          weights.push_back(w[i]);
        }
      }
      primitive.attributes["JOINTS_0"] = b.accessor(b.view(joints.data(), joints.size(), TINYGLTF_TARGET_ARRAY_BUFFER),
                                                    TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, count, TINYGLTF_TYPE_VEC4);
      primitive.attributes["WEIGHTS_0"] = b.floats(weights, 4, TINYGLTF_TYPE_VEC4, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    if (model.normal_group.size() == model.vertex_count()) {
      // Which vertices are one point of the surface (Mien's smooth normals across UV seams).
      std::vector<float> weld;
      for (uint32_t v = first; v < first + count; ++v) weld.push_back(float(model.normal_group[v]));
      primitive.attributes["_WELD"] = b.floats(weld, 1, TINYGLTF_TYPE_SCALAR, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    std::vector<uint32_t> local;
    for (uint32_t i = surface.first_index; i < surface.first_index + surface.index_count; ++i) {
      const uint32_t v = model.indices[i];
      if (v < first || v >= first + count) return Error{"surface " + surface.name + " indexes another surface"};
      local.push_back(v - first);
    }
    if (count <= 65536) {
      std::vector<uint16_t> shorts(local.begin(), local.end());
      primitive.indices = b.accessor(b.view(shorts.data(), shorts.size() * 2, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                     TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, shorts.size(), TINYGLTF_TYPE_SCALAR);
    } else {
      primitive.indices = b.accessor(b.view(local.data(), local.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                     TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, local.size(), TINYGLTF_TYPE_SCALAR);
    }
    for (size_t t = 0; t < model.targets.size(); ++t) {
      std::vector<glm::vec3> positions(position_deltas[t].begin() + first, position_deltas[t].begin() + first + count);
      std::vector<glm::vec3> normals(normal_deltas[t].begin() + first, normal_deltas[t].begin() + first + count);
      primitive.targets.push_back(
          {{"POSITION", b.sparse_vec3(positions, 0.0f)}, {"NORMAL", b.sparse_vec3(normals, kMinNormalDelta)}});
    }

    const Material& m = surface.material;
    tinygltf::Material material;
    material.name = m.name;
    material.doubleSided = m.double_sided;
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = m.roughness;
    material.pbrMetallicRoughness.baseColorFactor = {m.base_color.x, m.base_color.y, m.base_color.z, 1.0};
    if (!m.texture.empty()) {
      auto texture = texture_index(m.texture);
      if (!texture.ok()) return texture.error();
      material.pbrMetallicRoughness.baseColorTexture.index = *texture;
      // The texture holds the colour; Mien's untextured modes show the one in extras.
      material.pbrMetallicRoughness.baseColorFactor = {1.0, 1.0, 1.0, 1.0};
    }
    json extra = {{"skin_tinted", m.skin_tinted},
                  {"specular", m.specular_scale},
                  {"color", {m.base_color.x, m.base_color.y, m.base_color.z}}};
    if (m.wrap != glm::vec3(0.0f)) extra["wrap"] = {m.wrap.x, m.wrap.y, m.wrap.z};
    if (m.gloss != 1.0f) extra["gloss"] = m.gloss;
    if (m.anisotropy != 0.0f) extra["anisotropy"] = m.anisotropy;
    material.extras = tinygltf::Value(tinygltf::Value::Object{{"mien", io::to_gltf_value(extra)}});
    gltf.materials.push_back(material);
    primitive.material = int(gltf.materials.size() - 1);
    mesh.primitives.push_back(std::move(primitive));
  }
  json names = json::array();
  for (const MorphTarget& t : model.targets) names.push_back(t.name);
  mesh.extras = tinygltf::Value(tinygltf::Value::Object{{"targetNames", io::to_gltf_value(names)}});
  mesh.weights.assign(pose_weights.begin(), pose_weights.end());
  gltf.meshes.push_back(std::move(mesh));
  return Status::success();
}

// ---- the pose ---------------------------------------------------------------------------------

// Each morph target's weight for `parameters`, as deformation has it (mien/model/rig.hpp).
std::vector<float> target_weights(const FaceModel& model, std::span<const double> parameters) {
  std::vector<float> weights(model.targets.size(), 0.0f);
  target_weights_into(model, parameters, weights);
  return weights;
}

// ---- the animation ----------------------------------------------------------------------------

// What the exporter knows about one parameter's track over the exported frames.
struct TrackInfo {
  bool animated = false;   // two keys or more
  bool speech = false;     // a speech clip layers over it
  bool idle = false;       // idle life moves it
  bool behaviour = false;  // a speaker's behaviour moves it
  bool feeling = false;    // an expression a clip's text chose moves it
  Interpolation interpolation = Interpolation::linear;
  std::vector<double> knots;  // its keys inside the range, and where it crosses a kink (below)
};

class AnimationWriter {
 public:
  AnimationWriter(GltfBuilder& b, const FaceModel& model, const AnimationClip& clip, double from, double to)
      : b_(b), model_(model), clip_(clip), from_(from), to_(to) {
    tracks_.resize(model.parameters.size());
    for (const ClipMouth& mouth : clip.speech().clips())
      for (const MouthTrack& track : mouth.tracks) tracks_[track.parameter].speech = true;
    for (size_t p = 0; p < model.parameters.size(); ++p) {
      TrackInfo& t = tracks_[p];
      t.idle = clip.idle().drives(p);
      t.behaviour = clip.behaviour().drives(p);
      t.feeling = clip.feeling().drives(p);
      const TrackCurve curve = clip.curve_of(p);
      t.animated = curve.keys.size() >= 2;
      t.interpolation = curve.interpolation;
      if (!t.animated) continue;
      for (const Key& key : curve.keys)
        if (key.frame > from && key.frame < to) t.knots.push_back(key.frame);
      if (t.interpolation != Interpolation::step) add_kink_crossings(p, curve);
    }
  }

  // The weights of every morph target: one channel for the mesh node.
  GlbChannel weights_channel() {
    std::vector<size_t> drivers;  // parameters that drive morph targets and move
    for (size_t p = 0; p < model_.parameters.size(); ++p)
      if (!model_.parameters[p].morphs.empty() &&
          (tracks_[p].animated || tracks_[p].speech || tracks_[p].idle || tracks_[p].behaviour || tracks_[p].feeling))
        drivers.push_back(p);
    GlbChannel channel{.node = "face", .path = "weights"};
    const Form form = form_of(drivers, false);
    channel.interpolation = form.interpolation;
    channel.sampled = form.sampled;
    channel.reason = form.reason;
    const std::vector<double> frames = form.sampled ? sampled_frames(drivers) : knots_of(drivers);
    std::vector<float> out;
    SampledFrame sample;
    sample.parameters.resize(model_.parameters.size());
    for (double f : frames) {
      clip_.sample_into(f, sample);
      const std::vector<float> weights = target_weights(model_, sample.parameters);
      if (channel.interpolation != "CUBICSPLINE") {
        out.insert(out.end(), weights.begin(), weights.end());
        continue;
      }
      // In-tangent, value, out-tangent: each weight's slope per second just before and just
      // after the knot (a bend in a mapping gives two).
      const std::vector<float> in = weight_slopes(f, true), out_tangent = weight_slopes(f, false);
      out.insert(out.end(), in.begin(), in.end());
      out.insert(out.end(), weights.begin(), weights.end());
      out.insert(out.end(), out_tangent.begin(), out_tangent.end());
    }
    channel.keys = frames.size();
    add_channel(0, "weights", frames, out, TINYGLTF_TYPE_SCALAR, channel.interpolation);
    return channel;
  }

  // A joint's rotation channel.
  GlbChannel rotation_channel(size_t joint, int node) {
    std::vector<size_t> drivers;
    for (size_t p = 0; p < model_.parameters.size(); ++p)
      for (const RotationDriver& r : model_.parameters[p].rotations)
        if (size_t(r.joint) == joint &&
            (tracks_[p].animated || tracks_[p].speech || tracks_[p].idle || tracks_[p].behaviour || tracks_[p].feeling))
          drivers.push_back(p);
    GlbChannel channel{.node = model_.joints[joint].name, .path = "rotation"};
    const Form form = form_of(drivers, true);
    channel.interpolation = form.interpolation;
    channel.sampled = form.sampled;
    channel.reason = form.reason;
    const std::vector<double> frames = form.sampled ? sampled_frames(drivers) : knots_of(drivers);
    std::vector<float> out;
    SampledFrame sample;
    sample.parameters.resize(model_.parameters.size());
    glm::dquat previous(1.0, 0.0, 0.0, 0.0);
    for (double f : frames) {
      clip_.sample_into(f, sample);
      glm::dquat q = glm::normalize(joint_rotation(model_, joint, sample.parameters));
      if (glm::dot(q, previous) < 0.0) q = -q;  // the short way round, as slerp takes it
      previous = q;
      out.insert(out.end(), {float(q.x), float(q.y), float(q.z), float(q.w)});
    }
    channel.keys = frames.size();
    add_channel(node, "rotation", frames, out, TINYGLTF_TYPE_VEC4, channel.interpolation);
    return channel;
  }

  void finish(const std::vector<GlbChannel>& channels) {
    json report = json::array();
    for (const GlbChannel& c : channels)
      report.push_back({{"node", c.node},
                        {"path", c.path},
                        {"interpolation", c.interpolation},
                        {"sampled", c.sampled},
                        {"keys", c.keys},
                        {"reason", c.reason}});
    animation_.name = "mien";
    animation_.extras = tinygltf::Value(tinygltf::Value::Object{
        {"mien", io::to_gltf_value(json{{"fps", clip_.fps()}, {"from", from_}, {"to", to_}, {"channels", report}})}});
    b_.gltf.animations.push_back(std::move(animation_));
  }

 private:
  struct Form {
    std::string interpolation;
    bool sampled = false;
    std::string reason;
  };

  // How a channel driven by `drivers` can be written (docs/interchange.md).
  Form form_of(const std::vector<size_t>& drivers, bool rotation) const {
    if (drivers.empty()) return {"LINEAR", false, "constant: no key frame moves it"};
    std::set<Interpolation> kinds;
    for (size_t p : drivers) {
      if (tracks_[p].speech)
        return {"LINEAR", true, "speech moves " + model_.parameters[p].name + ": sampled at every frame"};
      if (tracks_[p].idle)
        return {"LINEAR", true, "idle life moves " + model_.parameters[p].name + ": sampled at every frame"};
      if (tracks_[p].behaviour)
        return {"LINEAR", true,
                "the speaker's behaviour moves " + model_.parameters[p].name + ": sampled at every frame"};
      if (tracks_[p].feeling)
        return {"LINEAR", true,
                "an expression the text chose moves " + model_.parameters[p].name + ": sampled at every frame"};
      kinds.insert(tracks_[p].interpolation);
    }
    if (kinds == std::set<Interpolation>{Interpolation::step}) return {"STEP", false, "step keys, exact"};
    if (rotation) {
      if (drivers.size() > 1)
        return {"LINEAR", true, "the rotation composes several parameters: sampled at every frame"};
      if (kinds == std::set<Interpolation>{Interpolation::linear})
        return {"LINEAR", false, "one parameter, linear keys: slerp about one axis, exact"};
      return {"LINEAR", true, "a quaternion is not a cubic of the parameter: sampled at every frame"};
    }
    if (kinds.count(Interpolation::step))
      return {"LINEAR", true, "step keys mixed with curves in one weights channel: sampled at every frame"};
    if (kinds == std::set<Interpolation>{Interpolation::linear})
      return {"LINEAR", false, "linear keys, exact (knots where a weight's mapping bends)"};
    return {"CUBICSPLINE", false, "cubic in-betweens with exact tangents (knots where a weight's mapping bends)"};
  }

  // Frames from `from` to `to`, one apart, and `to` itself; and the drivers' keys between them,
  // so that a key between frames is still met exactly.
  std::vector<double> sampled_frames(const std::vector<size_t>& drivers) const {
    std::vector<double> frames = knots_of(drivers);
    for (double f = from_ + 1.0; f < to_ - 1e-9; f += 1.0) frames.push_back(f);
    std::sort(frames.begin(), frames.end());
    std::vector<double> out;
    for (double f : frames)
      if (out.empty() || time_of(f) > time_of(out.back())) out.push_back(f);
    return out;
  }

  // The range's ends and every driver's knots, in order, one per time a float can tell apart.
  std::vector<double> knots_of(const std::vector<size_t>& drivers) const {
    std::vector<double> all{from_, to_};
    for (size_t p : drivers) all.insert(all.end(), tracks_[p].knots.begin(), tracks_[p].knots.end());
    std::sort(all.begin(), all.end());
    std::vector<double> out;
    for (double f : all)
      if (out.empty() || time_of(f) > time_of(out.back())) out.push_back(f);
    return out;
  }

  // A knot's time in seconds as a float, rounded down: a player asked for the frame's exact time
  // is then at or past the key, so a STEP key changes at its frame and not one frame late.
  float time_of(double frame) const {
    const double seconds = (frame - from_) / clip_.fps();
    float t = float(seconds);
    if (double(t) > seconds) t = std::nextafter(t, -INFINITY);
    return t;
  }

  // Each morph weight's slope per second at `frame`, from the left or the right: the drivers'
  // slopes (piecewise linear, so constant on each side of a knot) times the track's.
  std::vector<float> weight_slopes(double frame, bool before) const {
    std::vector<float> slopes(model_.targets.size(), 0.0f);
    for (size_t p = 0; p < model_.parameters.size(); ++p) {
      const Parameter& parameter = model_.parameters[p];
      if (parameter.morphs.empty() || !tracks_[p].animated) continue;
      const HermitePiece piece = clip_.curve_of(p).piece_at(frame, before);
      const double value = piece.value(frame), slope = piece.slope(frame);
      // Just beside the knot, on the side asked for: which linear part of each mapping applies.
      const double beside = value + (before ? -1 : 1) * slope * 1e-6;
      if (slope == 0.0 || beside < parameter.min || beside > parameter.max) continue;  // clamped: flat
      for (const MorphDriver& driver : parameter.morphs)
        slopes[size_t(driver.target)] += float(driver_slope(driver, beside) * slope * clip_.fps());
    }
    return slopes;
  }

  // The mapping's slope (weight per unit of the parameter) at `value`, between its keys.
  static double driver_slope(const MorphDriver& driver, double value) {
    const auto& k = driver.keys;
    for (size_t i = 0; i + 1 < k.size(); ++i)
      if (value > k[i].first && value < k[i + 1].first)
        return (k[i + 1].second - k[i].second) / (k[i + 1].first - k[i].first);
    return 0.0;
  }

  // A morph weight is linear in its parameter between the mapping's keys, and the parameter is
  // clamped to its range: a knot wherever the curve crosses one of those values keeps every
  // stretch between knots one cubic, so CUBICSPLINE and LINEAR stay exact.
  void add_kink_crossings(size_t p, const TrackCurve& curve) {
    const Parameter& parameter = model_.parameters[p];
    std::vector<double> kinks{parameter.min, parameter.max};
    for (const MorphDriver& driver : parameter.morphs)
      for (const auto& key : driver.keys) kinks.push_back(key.first);
    std::vector<double> bounds{from_, to_};
    for (const Key& key : curve.keys)
      if (key.frame > from_ && key.frame < to_) bounds.push_back(key.frame);
    std::sort(bounds.begin(), bounds.end());
    for (size_t s = 0; s + 1 < bounds.size(); ++s) {
      const HermitePiece piece = curve.piece_at(bounds[s]);
      // Monotone stretches: between the ends and the cubic's turning points.
      std::vector<double> cuts{bounds[s], bounds[s + 1]};
      for (double f : turning_points(piece))
        if (f > bounds[s] && f < bounds[s + 1]) cuts.push_back(f);
      std::sort(cuts.begin(), cuts.end());
      for (size_t c = 0; c + 1 < cuts.size(); ++c)
        for (double kink : kinks) {
          double a = cuts[c], z = cuts[c + 1];
          const double va = piece.value(a) - kink, vz = piece.value(z) - kink;
          if (va == 0.0 || vz == 0.0 || (va < 0) == (vz < 0)) continue;
          for (int i = 0; i < 80 && z - a > 1e-12; ++i) {  // bisection: the stretch is monotone
            const double m = 0.5 * (a + z);
            ((piece.value(m) - kink < 0) == (va < 0) ? a : z) = m;
          }
          tracks_[p].knots.push_back(0.5 * (a + z));
        }
    }
  }

  static std::vector<double> turning_points(const HermitePiece& piece) {
    std::vector<double> out;
    if (!(piece.frame1 > piece.frame0)) return out;
    const double h = piece.frame1 - piece.frame0;
    const double A = 6 * piece.value0 - 6 * piece.value1 + 3 * h * piece.slope0 + 3 * h * piece.slope1;
    const double B = -6 * piece.value0 + 6 * piece.value1 - 4 * h * piece.slope0 - 2 * h * piece.slope1;
    const double C = h * piece.slope0;
    if (std::abs(A) < 1e-15) {
      if (std::abs(B) > 1e-15) out.push_back(piece.frame0 - C / B * h);
    } else if (const double d = B * B - 4 * A * C; d >= 0) {
      out.push_back(piece.frame0 + h * (-B + std::sqrt(d)) / (2 * A));
      out.push_back(piece.frame0 + h * (-B - std::sqrt(d)) / (2 * A));
    }
    return out;
  }

  void add_channel(int node, const std::string& path, const std::vector<double>& frames,
                   const std::vector<float>& values, int value_type, const std::string& interpolation) {
    std::vector<float> times;
    for (double f : frames) times.push_back(time_of(f));
    tinygltf::AnimationSampler sampler;
    sampler.input = b_.floats(times, 1, TINYGLTF_TYPE_SCALAR, true);
    sampler.output = b_.floats(values, value_type == TINYGLTF_TYPE_VEC4 ? 4 : 1, value_type, false);
    sampler.interpolation = interpolation;
    animation_.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = int(animation_.samplers.size() - 1);
    channel.target_node = node;
    channel.target_path = path;
    animation_.channels.push_back(channel);
  }

  GltfBuilder& b_;
  const FaceModel& model_;
  const AnimationClip& clip_;
  double from_, to_;
  std::vector<TrackInfo> tracks_;
  tinygltf::Animation animation_;
};

}  // namespace

Result<GlbFile> export_glb(const FaceModel& shown, const Animation& animation, const ParameterValues& base,
                           const GlbOptions& options, const LipSync* lipsync) {
  // As the file stood at rest, when asked: its rest positions, and normals from them.
  std::optional<FaceModel> as_filed;
  if (options.file_rest_pose && !shown.file_rest_positions.empty()) {
    as_filed = shown;
    as_filed->rest_positions = shown.file_rest_positions;
    compute_normals_into(*as_filed, as_filed->rest_positions, as_filed->rest_normals);
    as_filed->rest_pose.clear();
  }
  const FaceModel& model = as_filed ? *as_filed : shown;
  if (model.targets.empty() && model.joints.empty()) return Error{"the model has no morph targets and no joints"};
  auto compiled = AnimationClip::compile(animation, model, base, Light{}, lipsync);
  if (!compiled.ok()) return compiled.error();
  const AnimationClip& clip = *compiled;
  const double from = options.from, to = options.to < 0 ? clip.last_frame() : options.to;
  if (!(from >= 0 && to >= from)) return Error{"the range must have 0 ≤ from ≤ to"};
  if ((to - from) + 1 > double(kMaxGlbSamples))
    return Error{"the range holds more than the " + std::to_string(kMaxGlbSamples) + " frames an export may have"};

  GltfBuilder b;
  tinygltf::Model& gltf = b.gltf;
  gltf.asset.version = "2.0";
  gltf.asset.generator = "Mien";

  SampledFrame first;
  first.parameters.resize(model.parameters.size());
  clip.sample_into(from, first);
  if (Status s = add_mesh(b, model, target_weights(model, first.parameters)); !s.ok()) return s.error();

  // Nodes: 0 the skinned mesh, then the joints, parents first as the model lists them; each
  // joint sits at its pivot relative to its parent and turns as the rig turns it.
  tinygltf::Node mesh_node;
  mesh_node.name = "face";
  mesh_node.mesh = 0;
  tinygltf::Scene scene;
  scene.name = "mien";
  scene.nodes.push_back(0);
  if (!model.joints.empty()) {
    mesh_node.skin = 0;
    tinygltf::Skin skin;
    skin.name = "rig";
    std::vector<float> inverse_bind;
    for (size_t j = 0; j < model.joints.size(); ++j) {
      const Joint& joint = model.joints[j];
      tinygltf::Node node;
      node.name = joint.name;
      const glm::vec3 t = joint.parent < 0 ? joint.pivot : joint.pivot - model.joints[size_t(joint.parent)].pivot;
      node.translation = {t.x, t.y, t.z};
      const glm::dquat q = glm::normalize(joint_rotation(model, j, first.parameters));
      if (q != glm::dquat(1.0, 0.0, 0.0, 0.0)) node.rotation = {q.x, q.y, q.z, q.w};
      gltf.nodes.push_back(node);  // node 1 + j (the mesh node goes in front below)
      if (joint.parent < 0)
        scene.nodes.push_back(int(1 + j));
      else
        gltf.nodes[size_t(joint.parent)].children.push_back(int(1 + j));
      skin.joints.push_back(int(1 + j));
      const float m[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -joint.pivot.x, -joint.pivot.y, -joint.pivot.z, 1};
      inverse_bind.insert(inverse_bind.end(), m, m + 16);
    }
    skin.inverseBindMatrices = b.floats(inverse_bind, 16, TINYGLTF_TYPE_MAT4, false);
    if (model.joints.size() > 0) skin.skeleton = 1;
    gltf.skins.push_back(skin);
  }
  gltf.nodes.insert(gltf.nodes.begin(), mesh_node);
  gltf.scenes.push_back(scene);
  gltf.defaultScene = 0;

  GlbFile file;
  const bool moves = clip.last_frame() > 0.0 || !clip.speech().empty() || clip.idle().active();
  if (moves && to > from) {
    AnimationWriter writer(b, model, clip, from, to);
    if (!model.targets.empty()) file.channels.push_back(writer.weights_channel());
    for (size_t j = 0; j < model.joints.size(); ++j) {
      // A joint no parameter turns (the default bust's body) never moves: no channel.
      bool turned = false;
      for (const Parameter& p : model.parameters)
        for (const RotationDriver& r : p.rotations) turned = turned || size_t(r.joint) == j;
      if (turned) file.channels.push_back(writer.rotation_channel(j, int(1 + j)));
    }
    writer.finish(file.channels);
  }

  gltf.extras = tinygltf::Value(tinygltf::Value::Object{{"mien", io::to_gltf_value(rig_json(model))}});
  b.add_buffer();

  tinygltf::TinyGLTF writer;
  std::ostringstream stream;
  if (!writer.WriteGltfSceneToStream(&gltf, stream, false, true)) return Error{"tinygltf could not write the glb"};
  const std::string bytes = stream.str();
  file.bytes.assign(bytes.begin(), bytes.end());
  return file;
}

}  // namespace mien
