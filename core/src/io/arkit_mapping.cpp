#include "mien/arkit.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>

namespace mien {

const std::array<std::string_view, kArkitShapeCount> kArkitShapes = {"eyeBlinkLeft",
                                                                     "eyeLookDownLeft",
                                                                     "eyeLookInLeft",
                                                                     "eyeLookOutLeft",
                                                                     "eyeLookUpLeft",
                                                                     "eyeSquintLeft",
                                                                     "eyeWideLeft",
                                                                     "eyeBlinkRight",
                                                                     "eyeLookDownRight",
                                                                     "eyeLookInRight",
                                                                     "eyeLookOutRight",
                                                                     "eyeLookUpRight",
                                                                     "eyeSquintRight",
                                                                     "eyeWideRight",
                                                                     "jawForward",
                                                                     "jawRight",
                                                                     "jawLeft",
                                                                     "jawOpen",
                                                                     "mouthClose",
                                                                     "mouthFunnel",
                                                                     "mouthPucker",
                                                                     "mouthRight",
                                                                     "mouthLeft",
                                                                     "mouthSmileLeft",
                                                                     "mouthSmileRight",
                                                                     "mouthFrownLeft",
                                                                     "mouthFrownRight",
                                                                     "mouthDimpleLeft",
                                                                     "mouthDimpleRight",
                                                                     "mouthStretchLeft",
                                                                     "mouthStretchRight",
                                                                     "mouthRollLower",
                                                                     "mouthRollUpper",
                                                                     "mouthShrugLower",
                                                                     "mouthShrugUpper",
                                                                     "mouthPressLeft",
                                                                     "mouthPressRight",
                                                                     "mouthLowerDownLeft",
                                                                     "mouthLowerDownRight",
                                                                     "mouthUpperUpLeft",
                                                                     "mouthUpperUpRight",
                                                                     "browDownLeft",
                                                                     "browDownRight",
                                                                     "browInnerUp",
                                                                     "browOuterUpLeft",
                                                                     "browOuterUpRight",
                                                                     "cheekPuff",
                                                                     "cheekSquintLeft",
                                                                     "cheekSquintRight",
                                                                     "noseSneerLeft",
                                                                     "noseSneerRight",
                                                                     "tongueOut"};

const std::array<std::string_view, kLiveLinkPoseCount> kLiveLinkPoseColumns = {
    "HeadYaw",     "HeadPitch",   "HeadRoll",      "LeftEyeYaw",  "LeftEyePitch",
    "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll"};

double ArkitMapping::Driver::weight_at(double value) const {
  if (keys.empty()) return 0.0;
  if (value <= keys.front().first) return keys.front().second;
  if (value >= keys.back().first) return keys.back().second;
  for (size_t i = 0; i + 1 < keys.size(); ++i)
    if (value <= keys[i + 1].first) {
      const double t = (value - keys[i].first) / (keys[i + 1].first - keys[i].first);
      return keys[i].second + t * (keys[i + 1].second - keys[i].second);
    }
  return keys.back().second;
}

Result<ArkitMapping> ArkitMapping::parse(const nlohmann::json& table, const FaceModel& model) {
  ArkitMapping m;
  m.model_ = &model;
  m.table_ = table;
  try {
    if (table.value("format", "") != "mien-arkit-mapping" || table.value("version", 0) != 1)
      return Error{"not a version 1 'mien-arkit-mapping' table"};
    for (const auto& [name, drivers] : table.at("shapes").items()) {
      const auto found = std::find(kArkitShapes.begin(), kArkitShapes.end(), name);
      if (found == kArkitShapes.end()) return Error{"'" + name + "' is not one of ARKit's 52 blendshapes"};
      for (const nlohmann::json& d : drivers) {
        Driver driver;
        const std::string parameter = d.at("parameter").get<std::string>();
        const int p = model.find_parameter(parameter);
        if (p < 0) return Error{name + ": the model has no parameter '" + parameter + "'"};
        driver.parameter = size_t(p);
        for (const nlohmann::json& key : d.at("keys"))
          driver.keys.emplace_back(key.at(0).get<double>(), key.at(1).get<double>());
        if (driver.keys.empty()) return Error{name + ": a driver without keys"};
        for (size_t k = 1; k < driver.keys.size(); ++k)
          if (!(driver.keys[k].first > driver.keys[k - 1].first)) return Error{name + ": keys must rise in value"};
        m.shapes_[size_t(found - kArkitShapes.begin())].push_back(std::move(driver));
      }
    }
    if (table.contains("pose")) {
      const char* const columns[] = {"Head", "LeftEye", "RightEye"};
      for (int i = 0; i < 3; ++i)
        if (table["pose"].contains(columns[i])) {
          const std::string joint = table["pose"][columns[i]].get<std::string>();
          m.pose_joints_[size_t(i)] = model.find_joint(joint);
          if (m.pose_joints_[size_t(i)] < 0)
            return Error{std::string(columns[i]) + ": the model has no joint '" + joint + "'"};
        }
    }
  } catch (const nlohmann::json::exception& e) {
    return Error{std::string("bad ARKit mapping: ") + e.what()};
  }
  return m;
}

Result<ArkitMapping> ArkitMapping::load(const std::filesystem::path& file, const FaceModel& model) {
  std::ifstream in(file);
  if (!in) return Error{"cannot read " + file.string()};
  const nlohmann::json table = nlohmann::json::parse(in, nullptr, false);
  if (table.is_discarded()) return Error{file.string() + " is not JSON"};
  auto mapping = parse(table, model);
  if (!mapping.ok()) return Error{file.string() + ": " + mapping.error().message};
  return mapping;
}

std::shared_ptr<const ArkitMapping> ArkitMapping::shared(const FaceModel& model) {
  static std::mutex lock;
  static std::map<const FaceModel*, std::shared_ptr<const ArkitMapping>> loaded;
  std::lock_guard guard(lock);
  if (const auto found = loaded.find(&model); found != loaded.end()) return found->second;
  auto result = load(default_data_dir() / "arkit-mapping.json", model);
  return loaded[&model] = result.ok() ? std::make_shared<const ArkitMapping>(std::move(result).value()) : nullptr;
}

void ArkitMapping::weights(std::span<const double> parameters, std::span<double> out) const {
  for (size_t s = 0; s < kArkitShapeCount && s < out.size(); ++s) {
    double w = 0.0;
    for (const Driver& d : shapes_[s]) w += d.weight_at(parameters[d.parameter]);
    out[s] = std::clamp(w, 0.0, 1.0);
  }
}

void ArkitMapping::pose(std::span<const double> parameters, std::span<double> out) const {
  std::fill(out.begin(), out.end(), 0.0);
  for (size_t i = 0; i < 3; ++i) {
    if (pose_joints_[i] < 0) continue;
    for (size_t p = 0; p < model_->parameters.size(); ++p)
      for (const RotationDriver& r : model_->parameters[p].rotations) {
        if (r.joint != pose_joints_[i]) continue;
        const double radians = parameters[p] * r.degrees_per_unit * M_PI / 180.0;
        // Yaw about y, pitch about x, roll about z.
        out[3 * i] += radians * double(r.axis.y);
        out[3 * i + 1] += radians * double(r.axis.x);
        out[3 * i + 2] += radians * double(r.axis.z);
      }
  }
}

nlohmann::json ArkitMapping::to_json() const {
  return table_;
}

std::string live_link_timecode(double seconds, double fps) {
  const long millis = std::lround(seconds * 1000.0);
  const long whole = millis / 1000, ms = millis % 1000;
  const long frame = std::min(long(std::floor(double(ms) / 1000.0 * fps + 1e-6)), long(std::ceil(fps)) - 1);
  char text[40];
  std::snprintf(text, sizeof text, "%02ld:%02ld:%02ld:%02ld.%03ld", whole / 3600, whole / 60 % 60, whole % 60, frame,
                ms);
  return text;
}

}  // namespace mien
