// The avatar's rig (avatar_rig.hpp): the reference's parameters driving the avatar's own shapes
// and bones, found by the names ARKit, Oculus and VRM give them.
#include "io/avatar_rig.hpp"

#include <algorithm>
#include <set>
#include <utility>

#include "mien/animation/lipsync.hpp"
#include "mien/base/text.hpp"
#include "mien/io/arkit.hpp"

namespace mien::io {
namespace {

Error rig_error(const std::string& what) {
  return Error{"avatar: " + what, ErrorCode::invalid_input};
}

using Keys = std::vector<std::pair<double, double>>;

// Without ARKit's shapes, the Oculus visemes and VRM's expressions stand in for the mouth, the
// lids, the smile and the gaze.
struct Fallback {
  const char* parameter;
  const char* target;
  Keys keys;
};
const std::vector<Fallback>& fallbacks() {
  static const std::vector<Fallback> table = {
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
  return table;
}

class RigBuilder {
 public:
  RigBuilder(FaceModel& model, const FaceModel& reference, const AvatarParts& parts)
      : model_(model), reference_(reference), parts_(parts) {}

  // The reference's parameters, driving nothing yet.
  void copy_parameters() {
    for (const Parameter& p : reference_.parameters) {
      Parameter copy = p;
      copy.morphs.clear();
      copy.rotations.clear();
      model_.parameters.push_back(std::move(copy));
    }
  }

  void drive_arkit_shapes(const ArkitMapping& mapping) {
    for (size_t s = 0; s < kArkitShapeCount; ++s) {
      const int target = target_of(std::string(kArkitShapes[s]));
      if (target < 0) continue;
      for (const ArkitMapping::Driver& d : mapping.drivers_of(s))
        if (drive(reference_.parameters[d.parameter].name, target, d.keys))
          shapes_used_.insert(std::string(kArkitShapes[s]));
    }
  }

  // Only parameters no ARKit shape drives; the gaze only when there are no eye bones to turn.
  void drive_fallbacks() {
    std::set<std::string> driven;
    for (const Parameter& p : model_.parameters)
      if (!p.morphs.empty()) driven.insert(p.name);
    for (const Fallback& f : fallbacks()) {
      if (driven.count(f.parameter)) continue;
      const bool gaze = std::string(f.parameter).rfind("gaze", 0) == 0;
      if (gaze && parts_.joint_of_role[kLeftEye] >= 0) continue;  // the eye bones turn instead
      if (drive(f.parameter, target_of(f.target), f.keys)) shapes_used_.insert(f.target);
    }
  }

  // The reference's bone drivers, on this avatar's joints of the same role.
  void drive_bones() {
    for (size_t p = 0; p < reference_.parameters.size(); ++p)
      for (const RotationDriver& r : reference_.parameters[p].rotations) {
        const std::string role = reference_.joints[size_t(r.joint)].name;
        int joint = -1;
        for (int k = 0; k < kRoleCount; ++k)
          if (role == kAvatarJointNames[k]) joint = parts_.joint_of_role[size_t(k)];
        // Without a neck bone the head takes the neck's share of each turn as well.
        if (role == "neck" && joint < 0) joint = parts_.joint_of_role[kHead];
        if (joint < 0) continue;
        // The jaw bone opens the mouth only when no shape does.
        if (role == "jaw" && has_morphs("jawangle")) continue;
        RotationDriver copy = r;
        copy.joint = joint;
        auto& rotations = model_.parameters[p].rotations;
        const auto same = std::find_if(rotations.begin(), rotations.end(), [&](const RotationDriver& d) {
          return d.joint == joint && d.axis == copy.axis;
        });
        if (same != rotations.end())
          same->degrees_per_unit += copy.degrees_per_unit;  // a neck's share folded into the head
        else
          rotations.push_back(copy);
        bones_used_.insert(role);
      }
  }

  // Speech through the avatar's own viseme shapes (mien/animation/lipsync.hpp) when it has one
  // for every sound: a parameter per shape after the reference's, which speech alone moves.
  void add_viseme_parameters() {
    size_t sounds = 0;
    for (const VisemeShape& v : kVisemeShapes)
      if (v.viseme != "sil" && target_of(std::string(v.shape)) >= 0) ++sounds;
    if (sounds != kVisemeShapes.size() - 1) return;
    for (const VisemeShape& v : kVisemeShapes) {
      Parameter p;
      p.name = v.shape;
      p.label = "Viseme " + std::string(v.viseme);
      p.group = "viseme";
      p.description = "speech: the weight of the avatar's own " + p.name + " shape";
      if (const int target = target_of(p.name); target >= 0) {
        p.morphs.push_back({target, {{0, 0}, {1, 1}}});
        shapes_used_.insert(p.name);
      }
      model_.parameters.push_back(std::move(p));
    }
  }

  bool drives_anything() const { return !shapes_used_.empty() || !bones_used_.empty(); }

  Error nothing_known() const {
    std::string targets, bones;
    for (size_t t = 0; t < model_.targets.size() && t < 12; ++t) targets += (t ? ", " : "") + model_.targets[t].name;
    for (size_t n = 0; n < parts_.bone_names.size() && n < 12; ++n) bones += (n ? ", " : "") + parts_.bone_names[n];
    return rig_error(
        "no morph target or bone the rig knows: looked for ARKit's 52 blendshape names (jawOpen, eyeBlinkLeft, "
        "mouthSmileLeft, …), Oculus visemes (viseme_sil … viseme_U), VRM 1.0 expressions (aa, blink, happy, …) and "
        "head, jaw and eye bones (Head, Jaw, LeftEye, RightEye); found targets [" +
        targets + "] and nodes [" + bones + "]");
  }

 private:
  // A target of that name that moves something, or −1.
  int target_of(const std::string& target_name) const {
    const auto found = parts_.target_by_name.find(ascii_lowercase(target_name));
    return found == parts_.target_by_name.end() || model_.targets[size_t(found->second)].vertices.empty()
               ? -1
               : found->second;
  }
  bool drive(const std::string& parameter, int target, Keys keys) {
    const int p = model_.find_parameter(parameter);
    if (p < 0 || target < 0) return false;
    model_.parameters[size_t(p)].morphs.push_back({target, std::move(keys)});
    return true;
  }
  bool has_morphs(const char* parameter) const {
    const int p = model_.find_parameter(parameter);
    return p >= 0 && !model_.parameters[size_t(p)].morphs.empty();
  }

  FaceModel& model_;
  const FaceModel& reference_;
  const AvatarParts& parts_;
  std::set<std::string> shapes_used_, bones_used_;
};

}  // namespace

Status derive_avatar_rig(FaceModel& model, const FaceModel& reference, const AvatarParts& parts) {
  const auto mapping = ArkitMapping::shared(reference);
  if (!mapping) return Error{"avatar: the reference model has no ARKit mapping"};
  RigBuilder rig(model, reference, parts);
  rig.copy_parameters();
  rig.drive_arkit_shapes(*mapping);
  rig.drive_fallbacks();
  rig.drive_bones();
  rig.add_viseme_parameters();
  if (!rig.drives_anything()) return rig.nothing_known();
  return {};
}

}  // namespace mien::io
