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

#include "mien/animation/animation.hpp"
#include "mien/base/error.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/model/face_model.hpp"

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
  // The default data's table for `model`, loaded on first use and kept with the model (freed
  // with it: FaceModel::derived); null when it does not fit.
  static std::shared_ptr<const ArkitMapping> shared(const FaceModel& model);

  // The 52 weights in kArkitShapes order, each the sum of its drivers, clamped to 0..1.
  void weights(std::span<const double> parameters, std::span<double> out) const;
  // HeadYaw, HeadPitch, HeadRoll, LeftEye…, RightEye… (radians): each joint's rotation about
  // its y, x and z axes, summed over the rig's drivers (the default rig turns each about one).
  // The head's is its turn on the body, so it sums the joints above it too (the neck's share);
  // the eyes' are their turn in the head, as Live Link Face gives them.
  void pose(std::span<const double> parameters, std::span<double> out) const;

  struct Driver {
    size_t parameter = 0;
    std::vector<std::pair<double, double>> keys;  // (value, weight), flat outside
    double weight_at(double value) const;
  };
  const std::vector<Driver>& drivers_of(size_t shape) const { return shapes_[shape]; }
  // The joint of Live Link's Head (0), LeftEye (1) and RightEye (2) angles, or -1.
  int pose_joint(size_t slot) const { return pose_joints_[slot]; }
  // Whether a rotation driver on `joint` turns that slot's angles: the slot's joint, and for the
  // head the joints above it.
  bool turns_pose(size_t slot, int joint) const;
  nlohmann::json to_json() const;

 private:
  const FaceModel* model_ = nullptr;
  std::array<std::vector<Driver>, kArkitShapeCount> shapes_;
  std::array<int, 3> pose_joints_{-1, -1, -1};  // head, left eye, right eye
  nlohmann::json table_;
};

// Live Link Face's timecode for a time: HH:MM:SS:FF.fff, FF the frame within its second at
// `fps` and .fff the thousandths of a frame after it (0 on whole frames).
std::string live_link_timecode(double seconds, double fps);

// A Live Link Face take: per row, its time from the first row and the shapes and angles it has.
struct LiveLinkTake {
  double fps = 0.0;
  std::vector<double> seconds;
  std::vector<std::array<double, kArkitShapeCount>> weights;  // kArkitShapes order; absent: 0
  std::vector<std::array<double, kLiveLinkPoseCount>> pose;   // absent: 0
  std::array<bool, kArkitShapeCount> has_shape{};
  std::array<bool, kLiveLinkPoseCount> has_pose{};
  std::vector<std::string> ignored_columns;  // names that are none of the above
};

// The most rows a take may have: an animation's key frames (kMaxKeyFrames).
inline constexpr size_t kMaxTakeRows = 10000;

// Reads a Live Link Face CSV: columns by name, ignoring case (`BlendShapeCount` or
// `BlendshapeCount`, any order, missing shapes allowed if one is there); the timecode as
// HH:MM:SS:FF[.fff] or as seconds. The frame rate is `fps` when given, else read from the
// timecodes (the standard rate above the largest FF). Every problem goes to `issues`, pointing at
// /line/N or /column/NAME.
Result<LiveLinkTake> parse_live_link_csv(std::string_view text, InputIssues& issues, double fps = 0.0);

// How well the parameters reproduce the take's weights.
struct TakeFit {
  size_t frames = 0;
  double rms = 0.0;    // over every frame and every shape the take has
  double worst = 0.0;  // the largest difference of one shape in one frame
  std::string worst_shape;
  double worst_time = 0.0;
};

// Key frames at the take's rate, one per row, whose parameters are fitted to the row's weights by
// bounded least squares through the mapping (each parameter within its range), and the head and
// eyes turned by the angle columns when the take has them. Linear in-betweens: a take is dense.
Result<Animation> animation_from_take(const FaceModel& model, const ArkitMapping& mapping, const LiveLinkTake& take,
                                      const ParameterValues& base, TakeFit& fit);

}  // namespace mien
