#include "mien/model/rig_table.hpp"

#include <cmath>

#include <glm/geometric.hpp>

namespace mien {

using nlohmann::json;

json morph_driver_json(const FaceModel& model, const MorphDriver& driver) {
  json keys = json::array();
  for (const auto& [value, weight] : driver.keys) keys.push_back({value, weight});
  return {{"target", model.targets[size_t(driver.target)].name}, {"keys", keys}};
}

json rotation_driver_json(const FaceModel& model, const RotationDriver& driver) {
  return {{"joint", model.joints[size_t(driver.joint)].name},
          {"axis", {driver.axis.x, driver.axis.y, driver.axis.z}},
          {"degrees_per_unit", driver.degrees_per_unit}};
}

json rig_table(const FaceModel& model) {
  json parameters = json::object();
  for (const Parameter& p : model.parameters) {
    json morphs = json::array(), bones = json::array();
    for (const MorphDriver& d : p.morphs) morphs.push_back(morph_driver_json(model, d));
    for (const RotationDriver& r : p.rotations) bones.push_back(rotation_driver_json(model, r));
    parameters[p.name] = {{"morphs", morphs}, {"bones", bones}};
  }
  json targets = json::array(), joints = json::array();
  for (const MorphTarget& t : model.targets) targets.push_back(t.name);
  for (const Joint& j : model.joints) joints.push_back(j.name);
  return {{"parameters", parameters}, {"morph_targets", targets}, {"joints", joints}};
}

namespace {

std::optional<MorphDriver> read_morph(const FaceModel& model, const Parameter& p, const JsonReader& r) {
  if (!r.object("{target, keys}")) return std::nullopt;
  r.only({"target", "keys"});
  MorphDriver driver;
  if (const auto name = r.required_string("target", kMaxRigNameLength)) {
    for (size_t t = 0; t < model.targets.size(); ++t)
      if (model.targets[t].name == *name) driver.target = int(t);
    if (driver.target < 0) r["target"].issue("the model has no morph target '" + *name + "'");
  }
  if (!r.has("keys")) {
    r.issue("keys is required");
    return std::nullopt;
  }
  const JsonReader keys = r["keys"];
  if (!keys.array("of [value, weight] pairs", kMaxKeysPerDriver)) return std::nullopt;
  if (keys.size() == 0) keys.issue("needs at least one [value, weight] pair");
  for (size_t k = 0; k < keys.size(); ++k) {
    const JsonReader key = keys[k];
    if (!key.array("[value, weight]", 2) || key.size() != 2) {
      if (key.value().is_array()) key.issue("must be [value, weight]");
      continue;
    }
    const auto value = key[0].number(p.min, p.max);
    const auto weight = key[1].number(-kMaxDriverWeight, kMaxDriverWeight);
    if (!value || !weight) continue;
    if (!driver.keys.empty() && *value <= driver.keys.back().first)
      key[0].issue("values must increase from key to key");
    driver.keys.emplace_back(*value, *weight);
  }
  return driver;
}

std::optional<RotationDriver> read_bone(const FaceModel& model, const JsonReader& r) {
  if (!r.object("{joint, axis, degrees_per_unit}")) return std::nullopt;
  r.only({"joint", "axis", "degrees_per_unit"});
  RotationDriver driver;
  if (const auto name = r.required_string("joint", kMaxRigNameLength)) {
    driver.joint = model.find_joint(*name);
    if (driver.joint < 0) r["joint"].issue("the model has no joint '" + *name + "'");
  }
  if (!r.has("axis")) {
    r.issue("axis is required");
  } else if (const auto axis = r["axis"].vec3(-1e6, 1e6)) {
    if (glm::length(*axis) < 1e-6f)
      r["axis"].issue("must not be zero");
    else
      driver.axis = glm::normalize(*axis);
  }
  if (const auto degrees = r.required_number("degrees_per_unit", -kMaxDegreesPerUnit, kMaxDegreesPerUnit))
    driver.degrees_per_unit = *degrees;
  return driver;
}

}  // namespace

std::shared_ptr<const FaceModel> model_with_rig(const FaceModel& model, const JsonReader& table) {
  const size_t issues_before = table.issues().size();
  if (!table.object("{parameters, morph_targets?, joints?}")) return nullptr;
  table.only({"parameters", "morph_targets", "joints"});
  if (!table.has("parameters")) {
    table.issue("parameters is required");
    return nullptr;
  }
  const JsonReader parameters = table["parameters"];
  if (!parameters.object("of parameter names, each {morphs, bones}")) return nullptr;
  auto out = std::make_shared<FaceModel>(model);
  for (Parameter& p : out->parameters) p.morphs.clear(), p.rotations.clear();
  for (const auto& [name, entry] : parameters.members()) {
    const int index = out->find_parameter(name);
    if (index < 0) {
      entry.issue("unknown parameter '" + name + "'");
      continue;
    }
    Parameter& p = out->parameters[size_t(index)];
    if (!entry.object("{morphs?, bones?}")) continue;
    entry.only({"morphs", "bones"});
    if (entry.has("morphs") && entry["morphs"].array("of {target, keys}", kMaxDriversPerParameter))
      for (size_t m = 0; m < entry["morphs"].size(); ++m)
        if (auto driver = read_morph(*out, p, entry["morphs"][m])) p.morphs.push_back(std::move(*driver));
    if (entry.has("bones") && entry["bones"].array("of {joint, axis, degrees_per_unit}", kMaxDriversPerParameter))
      for (size_t b = 0; b < entry["bones"].size(); ++b)
        if (auto driver = read_bone(*out, entry["bones"][b])) p.rotations.push_back(*driver);
  }
  if (table.issues().size() > issues_before) return nullptr;
  out->finalize();
  return out;
}

}  // namespace mien
