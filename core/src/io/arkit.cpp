#include "mien/io/arkit.hpp"
#include "mien/base/text.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <tuple>

#include "mien/model/parameters.hpp"
#include "mien/model/rig.hpp"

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
  return piecewise_linear(keys, value);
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
  return model.derived.get<ArkitMapping>([&]() -> std::shared_ptr<const ArkitMapping> {
    auto result = load(default_data_dir() / "arkit-mapping.json", model);
    return result.ok() ? std::make_shared<const ArkitMapping>(std::move(result).value()) : nullptr;
  });
}

void ArkitMapping::weights(std::span<const double> parameters, std::span<double> out) const {
  for (size_t s = 0; s < kArkitShapeCount && s < out.size(); ++s) {
    double w = 0.0;
    for (const Driver& d : shapes_[s]) w += d.weight_at(parameters[d.parameter]);
    out[s] = std::clamp(w, 0.0, 1.0);
  }
}

bool ArkitMapping::turns_pose(size_t slot, int joint) const {
  const int own = pose_joints_[slot];
  if (own < 0 || joint < 0) return false;
  if (slot != 0) return joint == own;
  for (int j = own; j >= 0; j = model_->joints[size_t(j)].parent)
    if (j == joint) return true;
  return false;
}

void ArkitMapping::pose(std::span<const double> parameters, std::span<double> out) const {
  std::fill(out.begin(), out.end(), 0.0);
  for (size_t i = 0; i < 3; ++i) {
    if (pose_joints_[i] < 0) continue;
    for (size_t p = 0; p < model_->parameters.size(); ++p)
      for (const RotationDriver& r : model_->parameters[p].rotations) {
        if (!turns_pose(i, r.joint)) continue;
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
  // In thousandths of a frame, so that rounding carries into frames, seconds and hours.
  const long long ticks = std::llround(seconds * fps * 1000.0);
  const long long per_second = std::llround(fps * 1000.0);
  const long long whole = ticks / per_second, within = ticks % per_second;
  const long long frame = within / 1000, part = within % 1000;
  char text[112];  // room for five numbers of 20 digits, as the compiler counts
  std::snprintf(text, sizeof text, "%02lld:%02lld:%02lld:%02lld.%03lld", whole / 3600, whole / 60 % 60, whole % 60,
                frame, part);
  return text;
}

// ---- Live Link Face takes in -----------------------------------------------------------------

namespace {

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t' || text.front() == '"')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' || text.back() == '"' || text.back() == '\r'))
    text.remove_suffix(1);
  return text;
}

std::vector<std::string_view> cells_of(std::string_view line) {
  std::vector<std::string_view> out;
  size_t start = 0;
  for (;;) {
    const size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) return out;
    start = comma + 1;
  }
}

std::optional<double> number_of(std::string_view cell) {
  if (cell.empty() || cell.size() > 64) return std::nullopt;
  const std::string text(cell);
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// HH:MM:SS:FF[.fff] → seconds without the frames, and the frames (with their fraction); or plain
// seconds (frames 0).
std::optional<std::pair<double, double>> timecode_of(std::string_view cell) {
  std::vector<std::string_view> parts;
  size_t start = 0;
  for (;;) {
    const size_t colon = cell.find(':', start);
    parts.push_back(cell.substr(start, colon == std::string_view::npos ? std::string_view::npos : colon - start));
    if (colon == std::string_view::npos) break;
    start = colon + 1;
  }
  if (parts.size() == 1) {
    const auto seconds = number_of(parts[0]);
    if (!seconds || *seconds < 0) return std::nullopt;
    return std::pair{*seconds, 0.0};
  }
  if (parts.size() != 4) return std::nullopt;
  double v[4];
  for (int i = 0; i < 4; ++i) {
    const auto n = number_of(parts[size_t(i)]);
    if (!n || *n < 0 || (i < 3 && *n != std::floor(*n))) return std::nullopt;
    v[i] = *n;
  }
  if (v[1] >= 60 || v[2] >= 60) return std::nullopt;
  return std::pair{v[0] * 3600 + v[1] * 60 + v[2], v[3]};
}

}  // namespace

Result<LiveLinkTake> parse_live_link_csv(std::string_view text, InputIssues& issues, double fps) {
  const size_t issues_before = issues.size();
  std::vector<std::string_view> lines;
  for (size_t start = 0; start < text.size();) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!trim(line).empty()) lines.push_back(line);
    start = end + 1;
  }
  if (lines.size() < 2) {
    issues.push_back({"", "a Live Link Face CSV needs its header and at least one row"});
    return issues_error(issues, issues_before);
  }
  if (lines.size() - 1 > kMaxTakeRows) {
    issues.push_back({"", std::to_string(lines.size() - 1) + " rows is more than the " + std::to_string(kMaxTakeRows) +
                              " key frames an animation may hold"});
    return issues_error(issues, issues_before);
  }
  LiveLinkTake take;
  const std::vector<std::string_view> header = cells_of(lines[0]);
  int time_column = -1;
  std::vector<int> shape_of(header.size(), -1), pose_of(header.size(), -1);
  std::map<std::string, size_t> seen;
  for (size_t c = 0; c < header.size(); ++c) {
    const std::string name = ascii_lowercase(header[c]);
    if (name.empty()) continue;
    if (seen.count(name)) {
      issues.push_back({"/column/" + json_pointer_token(std::string(header[c])), "is given twice"});
      continue;
    }
    seen[name] = c;
    if (name == "timecode" || name == "timestamp" || name == "time") {
      time_column = int(c);
      continue;
    }
    if (name == "blendshapecount") continue;
    bool known = false;
    for (size_t s = 0; s < kArkitShapeCount && !known; ++s)
      if (ascii_lowercase(kArkitShapes[s]) == name) shape_of[c] = int(s), take.has_shape[s] = known = true;
    for (size_t a = 0; a < kLiveLinkPoseCount && !known; ++a)
      if (ascii_lowercase(kLiveLinkPoseColumns[a]) == name) pose_of[c] = int(a), known = true;
    if (!known) take.ignored_columns.emplace_back(header[c]);
  }
  if (time_column < 0) issues.push_back({"/column/Timecode", "is missing"});
  if (std::none_of(take.has_shape.begin(), take.has_shape.end(), [](bool b) { return b; }))
    issues.push_back({"/column", "none of ARKit's 52 blendshape columns is there (EyeBlinkLeft, JawOpen, …)"});
  if (issues.size() > issues_before) return issues_error(issues, issues_before);

  std::vector<std::pair<double, double>> stamps;
  for (size_t l = 1; l < lines.size() && issues.size() - issues_before < 20; ++l) {
    const std::vector<std::string_view> cells = cells_of(lines[l]);
    const std::string at = "/line/" + std::to_string(l + 1);
    if (cells.size() != header.size()) {
      issues.push_back(
          {at, "has " + std::to_string(cells.size()) + " cells, the header " + std::to_string(header.size())});
      continue;
    }
    const auto stamp = timecode_of(cells[size_t(time_column)]);
    if (!stamp) {
      issues.push_back(
          {at + "/" + std::string(header[size_t(time_column)]),
           "'" + std::string(cells[size_t(time_column)]) + "' is not a timecode (HH:MM:SS:FF.fff) or seconds"});
      continue;
    }
    std::array<double, kArkitShapeCount> weights{};
    std::array<double, kLiveLinkPoseCount> pose{};
    for (size_t c = 0; c < cells.size(); ++c) {
      if (shape_of[c] < 0 && pose_of[c] < 0) continue;
      const auto v = number_of(cells[c]);
      if (!v) {
        issues.push_back({at + "/" + std::string(header[c]), "'" + std::string(cells[c]) + "' is not a number"});
        continue;
      }
      if (shape_of[c] >= 0) weights[size_t(shape_of[c])] = std::clamp(*v, 0.0, 1.0);
      if (pose_of[c] >= 0) {
        pose[size_t(pose_of[c])] = *v;
        if (*v != 0.0) take.has_pose[size_t(pose_of[c])] = true;  // all-zero columns: not tracked
      }
    }
    stamps.push_back(*stamp);
    take.weights.push_back(weights);
    take.pose.push_back(pose);
  }
  if (issues.size() > issues_before) return issues_error(issues, issues_before);

  // The frame rate: given, else the standard rate above the largest frame number seen.
  double largest = 0;
  bool frames = false;
  for (const auto& [seconds, frame] : stamps) {
    largest = std::max(largest, frame);
    frames = frames || frame > 0;
  }
  if (fps > 0) {
    take.fps = fps;
  } else if (frames) {
    for (double rate : {24.0, 25.0, 30.0, 48.0, 50.0, 60.0, 100.0, 120.0})
      if (rate > largest) {
        take.fps = rate;
        break;
      }
    if (take.fps == 0) {
      issues.push_back({"/fps", "frame numbers reach " + format_number(largest) + ", past 120 fps"});
      return issues_error(issues, issues_before);
    }
  } else {
    // Seconds: the rate of the rows' usual spacing.
    std::vector<double> steps;
    for (size_t i = 1; i < stamps.size(); ++i) steps.push_back(stamps[i].first - stamps[i - 1].first);
    std::sort(steps.begin(), steps.end());
    take.fps = steps.empty() || steps[steps.size() / 2] <= 0 ? 30.0 : 1.0 / steps[steps.size() / 2];
  }
  if (!(take.fps >= kMinFps && take.fps <= kMaxFps)) {
    issues.push_back({"/fps", "the take's " + format_number(take.fps) + " fps is outside 1..120"});
    return issues_error(issues, issues_before);
  }
  for (size_t i = 0; i < stamps.size(); ++i) {
    // Whole seconds and frames apart, each subtracted first: a time of day is large.
    const double t = (stamps[i].first - stamps[0].first) + (stamps[i].second - stamps[0].second) / take.fps;
    if (i > 0 && t <= take.seconds.back()) {
      issues.push_back({"/line/" + std::to_string(i + 2), "its time is not after the row before"});
      return issues_error(issues, issues_before);
    }
    take.seconds.push_back(t);
  }
  return take;
}

Result<Animation> animation_from_take(const FaceModel& model, const ArkitMapping& mapping, const LiveLinkTake& take,
                                      const ParameterValues& base, TakeFit& fit) {
  if (take.seconds.empty()) return Error{"the take has no rows"};
  const size_t n = model.parameters.size();
  // Parameters the angle columns give directly: each rotation driver on a pose joint, about the
  // axis of a column the take has.
  std::vector<double> angle_sum(n, 0.0);
  std::vector<int> angle_count(n, 0);
  std::vector<std::vector<std::tuple<size_t, double>>> from_angles(n);  // (column, degrees per unit)
  for (size_t p = 0; p < n; ++p) {
    // A turn shared by several joints (the neck's and the head's) is their sum.
    std::map<size_t, double> degrees_by_column;
    for (const RotationDriver& r : model.parameters[p].rotations)
      for (size_t slot = 0; slot < 3; ++slot) {
        if (!mapping.turns_pose(slot, r.joint)) continue;
        const double axis[3] = {r.axis.y, r.axis.x, r.axis.z};  // yaw, pitch, roll
        for (size_t a = 0; a < 3; ++a)
          if (std::abs(axis[a]) > 0.99 && take.has_pose[3 * slot + a])
            degrees_by_column[3 * slot + a] += r.degrees_per_unit * axis[a];
      }
    for (const auto& [column, degrees] : degrees_by_column) from_angles[p].emplace_back(column, degrees);
  }
  // The shape-driven parameters the fit solves for, and each one's bends.
  std::vector<size_t> solved;
  std::vector<std::vector<double>> bends(n);
  for (size_t s = 0; s < kArkitShapeCount; ++s)
    if (take.has_shape[s])
      for (const ArkitMapping::Driver& d : mapping.drivers_of(s))
        if (from_angles[d.parameter].empty()) {
          if (std::find(solved.begin(), solved.end(), d.parameter) == solved.end()) solved.push_back(d.parameter);
          for (const auto& key : d.keys) bends[d.parameter].push_back(key.first);
        }
  for (size_t p : solved) {
    const Parameter& param = model.parameters[p];
    auto& b = bends[p];
    b.push_back(param.min);
    b.push_back(param.max);
    b.erase(std::remove_if(b.begin(), b.end(), [&](double v) { return v < param.min || v > param.max; }), b.end());
    std::sort(b.begin(), b.end());
    b.erase(std::unique(b.begin(), b.end()), b.end());
  }

  Animation animation;
  animation.fps = take.fps;
  animation.interpolation = Interpolation::linear;
  ParameterValues values = base;
  std::array<double, kArkitShapeCount> got{};
  double squares = 0;
  size_t counted = 0;
  fit = {};
  for (size_t row = 0; row < take.seconds.size(); ++row) {
    const auto& want = take.weights[row];
    for (size_t p = 0; p < n; ++p) {
      if (from_angles[p].empty()) continue;
      double sum = 0;
      for (const auto& [column, degrees] : from_angles[p]) sum += take.pose[row][column] * 180.0 / M_PI / degrees;
      values[p] = clamp_parameter(model.parameters[p], sum / double(from_angles[p].size()));
    }
    // Coordinate descent: each parameter in turn takes the best value on each linear stretch of
    // its mappings, the others held; from the row before, so a take stays smooth.
    for (int sweep = 0; sweep < 40; ++sweep) {
      double moved = 0;
      for (size_t p : solved) {
        double best_value = values[p], best_cost = INFINITY;
        const auto& b = bends[p];
        for (size_t k = 0; k + 1 < b.size(); ++k) {
          const double lo = b[k], hi = b[k + 1], mid = 0.5 * (lo + hi);
          // On [lo, hi] every shape is A + B·value: A and B from the ends.
          double ab = 0, bb = 0;
          std::vector<std::pair<double, double>> lines;
          for (size_t s = 0; s < kArkitShapeCount; ++s) {
            if (!take.has_shape[s]) continue;
            double others = 0, at_lo = 0, at_hi = 0;
            bool touches = false;
            for (const ArkitMapping::Driver& d : mapping.drivers_of(s)) {
              if (d.parameter == p) {
                at_lo += d.weight_at(lo);
                at_hi += d.weight_at(hi);
                touches = true;
              } else {
                others += d.weight_at(values[d.parameter]);
              }
            }
            if (!touches) continue;
            const double B = (at_hi - at_lo) / (hi - lo);
            const double A = others + at_lo - B * lo - want[s];
            lines.emplace_back(A, B);
            ab += A * B;
            bb += B * B;
          }
          double v = bb > 1e-15 ? std::clamp(-ab / bb, lo, hi) : std::clamp(values[p], lo, hi);
          if (bb <= 1e-15 && (values[p] < lo || values[p] > hi)) v = mid;
          double cost = 0;
          for (const auto& [A, B] : lines) cost += (A + B * v) * (A + B * v);
          if (cost < best_cost - 1e-15) best_cost = cost, best_value = v;
        }
        moved = std::max(moved, std::abs(best_value - values[p]));
        values[p] = best_value;
      }
      if (moved < 1e-9) break;
    }
    mapping.weights(values, got);
    for (size_t s = 0; s < kArkitShapeCount; ++s) {
      if (!take.has_shape[s]) continue;
      const double e = got[s] - want[s];
      squares += e * e;
      ++counted;
      if (std::abs(e) > fit.worst) {
        fit.worst = std::abs(e);
        fit.worst_shape = std::string(kArkitShapes[s]);
        fit.worst_time = take.seconds[row];
      }
    }
    KeyFrame key;
    key.frame = std::round(take.seconds[row] * take.fps * 1000.0) / 1000.0;
    if (key.frame > kMaxFrame)  // a time of day that jumps by hours (found by fuzzing)
      return Error{"the take's row at " + format_number(take.seconds[row]) + " s is past frame " +
                   format_number(kMaxFrame) + ", the last an animation may have"};
    if (!animation.keyframes.empty() && key.frame <= animation.keyframes.back().frame) continue;
    for (size_t p = 0; p < n; ++p)
      if (!from_angles[p].empty() || std::find(solved.begin(), solved.end(), p) != solved.end())
        key.parameters[model.parameters[p].name] = values[p] + 0.0;  // no -0 in the file
    animation.keyframes.push_back(std::move(key));
  }
  fit.frames = animation.keyframes.size();
  fit.rms = counted ? std::sqrt(squares / double(counted)) : 0.0;
  return animation;
}

}  // namespace mien
