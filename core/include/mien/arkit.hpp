// Apple ARKit's 52 blendshape weights from a face's parameters (and, in time, back): the
// mapping table says which parameters move each shape (core/data/arkit-mapping.json,
// docs/interchange.md), and the head and eye angles of Live Link Face's columns come from the
// rig's joint rotations. A Mien animation or speech clip can then drive an ARKit avatar anywhere.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "mien/error.hpp"
#include "mien/face_model.hpp"

namespace mien {

inline constexpr size_t kArkitShapeCount = 52;
// The 52 names in the order Live Link Face writes its columns (which differs from Apple's list
// in JawRight/JawLeft and MouthRight/MouthLeft; readers go by name).
extern const std::array<std::string_view, kArkitShapeCount> kArkitShapes;
// Live Link Face's nine angle columns, after the shapes (radians).
inline constexpr size_t kLiveLinkPoseCount = 9;
extern const std::array<std::string_view, kLiveLinkPoseCount> kLiveLinkPoseColumns;

class ArkitMapping {
 public:
  // The table for `model` from its JSON (parameters checked against the model).
  static Result<ArkitMapping> parse(const nlohmann::json& table, const FaceModel& model);
  static Result<ArkitMapping> load(const std::filesystem::path& file, const FaceModel& model);
  // The default data's table for `model`, loaded on first use (null when it does not fit).
  static std::shared_ptr<const ArkitMapping> shared(const FaceModel& model);

  // The 52 weights in kArkitShapes order, each the sum of its drivers, clamped to 0..1.
  void weights(std::span<const double> parameters, std::span<double> out) const;
  // HeadYaw, HeadPitch, HeadRoll, LeftEye…, RightEye… (radians): each joint's rotation about
  // its y, x and z axes, summed over the rig's drivers (the default rig turns each about one).
  void pose(std::span<const double> parameters, std::span<double> out) const;

  struct Driver {
    size_t parameter = 0;
    std::vector<std::pair<double, double>> keys;  // (value, weight), flat outside
    double weight_at(double value) const;
  };
  const std::vector<Driver>& drivers_of(size_t shape) const { return shapes_[shape]; }
  nlohmann::json to_json() const;

 private:
  const FaceModel* model_ = nullptr;
  std::array<std::vector<Driver>, kArkitShapeCount> shapes_;
  std::array<int, 3> pose_joints_{-1, -1, -1};  // head, left eye, right eye
  nlohmann::json table_;
};

// Live Link Face's timecode for a time: HH:MM:SS:FF.mmm, FF the frame within its second at
// `fps` and mmm the milliseconds of the second.
std::string live_link_timecode(double seconds, double fps);

}  // namespace mien
