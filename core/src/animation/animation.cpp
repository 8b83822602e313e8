#include "mien/animation.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "mien/image.hpp"

namespace mien {
namespace {

using nlohmann::json;

// RFC 6901: "~" → "~0", "/" → "~1".
std::string pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

std::string known_interpolations() {
  std::string names;
  for (Interpolation i : {Interpolation::step, Interpolation::linear, Interpolation::bspline, Interpolation::cardinal,
                          Interpolation::cardinal_hold, Interpolation::monotone})
    names += (names.empty() ? "" : ", ") + std::string(interpolation_name(i));
  return names;
}

class Reader {
 public:
  Reader(const FaceModel& model, std::vector<AnimationIssue>& issues) : model_(model), issues_(issues) {}

  void issue(const std::string& pointer, const std::string& message) { issues_.push_back({pointer, message}); }

  // Reports every member of `object` not in `allowed`.
  void only(const json& object, const std::string& pointer, std::initializer_list<const char*> allowed) {
    for (const auto& [key, value] : object.items()) {
      bool known = false;
      for (const char* a : allowed) known |= key == a;
      if (!known) issue(pointer + "/" + pointer_token(key), "unknown field '" + key + "'");
    }
  }

  std::optional<double> number(const json& value, const std::string& pointer, double min, double max) {
    if (!value.is_number()) {
      issue(pointer, "must be a number");
      return std::nullopt;
    }
    const double v = value.get<double>();
    if (!std::isfinite(v)) {
      issue(pointer, "must be a finite number");
      return std::nullopt;
    }
    if (v < min || v > max) {
      issue(pointer,
            "value " + format_number(v) + " is outside its range " + format_number(min) + ".." + format_number(max));
      return std::nullopt;
    }
    return v;
  }

  std::optional<Interpolation> interpolation(const json& value, const std::string& pointer) {
    if (!value.is_string()) {
      issue(pointer, "must be a string (" + known_interpolations() + ")");
      return std::nullopt;
    }
    const auto parsed = parse_interpolation(value.get<std::string>());
    if (!parsed)
      issue(pointer,
            "unknown interpolation '" + value.get<std::string>() + "' (known: " + known_interpolations() + ")");
    return parsed;
  }

  std::optional<glm::vec3> vec3(const json& value, const std::string& pointer, double min, double max) {
    if (!value.is_array() || value.size() != 3) {
      issue(pointer, "must be an array of three numbers");
      return std::nullopt;
    }
    glm::vec3 out;
    bool ok = true;
    for (int i = 0; i < 3; ++i) {
      const auto c = number(value[size_t(i)], pointer + "/" + std::to_string(i), min, max);
      ok &= c.has_value();
      if (c) out[i] = float(*c);
    }
    return ok ? std::optional<glm::vec3>(out) : std::nullopt;
  }

  TrackSettings track(const json& value, const std::string& pointer) {
    TrackSettings settings;
    if (!value.is_object()) {
      issue(pointer, "must be an object with 'interpolation' and/or 'tension'");
      return settings;
    }
    only(value, pointer, {"interpolation", "tension"});
    if (value.contains("interpolation"))
      settings.interpolation = interpolation(value["interpolation"], pointer + "/interpolation");
    if (value.contains("tension")) settings.tension = number(value["tension"], pointer + "/tension", 0.0, 1.0);
    return settings;
  }

  std::optional<KeyFrame> keyframe(const json& value, const std::string& pointer) {
    if (!value.is_object()) {
      issue(pointer, "a key frame must be an object");
      return std::nullopt;
    }
    only(value, pointer, {"frame", "name", "parameters", "light"});
    KeyFrame key;
    bool ok = true;
    if (!value.contains("frame")) {
      issue(pointer + "/frame", "is required");
      ok = false;
    } else if (!value["frame"].is_number() || !std::isfinite(value["frame"].get<double>()) ||
               value["frame"].get<double>() < 0.0) {
      issue(pointer + "/frame", "must be a finite number ≥ 0");
      ok = false;
    } else {
      key.frame = value["frame"].get<double>();
    }
    if (value.contains("name")) {
      if (value["name"].is_string())
        key.name = value["name"].get<std::string>();
      else
        issue(pointer + "/name", "must be a string");
    }
    if (value.contains("parameters")) {
      const json& parameters = value["parameters"];
      if (!parameters.is_object()) {
        issue(pointer + "/parameters", "must be an object of parameter values");
      } else {
        for (const auto& [name, v] : parameters.items()) {
          const std::string at = pointer + "/parameters/" + pointer_token(name);
          const int index = model_.find_parameter(name);
          if (index < 0) {
            issue(at, "unknown parameter '" + name + "'");
            continue;
          }
          const Parameter& p = model_.parameters[size_t(index)];
          if (const auto n = number(v, at, p.min, p.max)) key.parameters[name] = *n;
        }
      }
    }
    if (value.contains("light")) {
      const json& light = value["light"];
      if (!light.is_object()) {
        issue(pointer + "/light", "must be an object with 'position' and 'color'");
      } else {
        only(light, pointer + "/light", {"position", "color"});
        for (const char* field : {"position", "color"})
          if (!light.contains(field)) issue(pointer + "/light/" + field, "is required");
        const auto position = light.contains("position") ? vec3(light["position"], pointer + "/light/position",
                                                                -kMaxLightCoordinate, kMaxLightCoordinate)
                                                         : std::nullopt;
        const auto color =
            light.contains("color") ? vec3(light["color"], pointer + "/light/color", 0.0, 1.0) : std::nullopt;
        if (position && color) key.light = LightKey{*position, *color};
      }
    }
    return ok ? std::optional<KeyFrame>(std::move(key)) : std::nullopt;
  }

  Animation document(const json& doc) {
    Animation animation;
    if (!doc.is_object()) {
      issue("", "an animation must be a JSON object");
      return animation;
    }
    only(doc, "", {"format", "version", "fps", "interpolation", "tension", "tracks", "keyframes"});
    if (!doc.contains("format"))
      issue("/format", "is required (\"mien-animation\")");
    else if (doc["format"] != "mien-animation")
      issue("/format", "must be \"mien-animation\"");
    if (!doc.contains("version")) {
      issue("/version", "is required (" + std::to_string(kAnimationFormatVersion) + ")");
    } else if (!doc["version"].is_number_integer() || doc["version"].get<int64_t>() != kAnimationFormatVersion) {
      issue("/version", "unsupported version " + doc["version"].dump() + " (this Mien reads version " +
                            std::to_string(kAnimationFormatVersion) + ")");
    }
    if (doc.contains("fps"))
      if (const auto fps = number(doc["fps"], "/fps", kMinFps, kMaxFps)) animation.fps = *fps;
    if (doc.contains("interpolation"))
      if (const auto i = interpolation(doc["interpolation"], "/interpolation")) animation.interpolation = *i;
    if (doc.contains("tension"))
      if (const auto t = number(doc["tension"], "/tension", 0.0, 1.0)) animation.tension = *t;
    if (doc.contains("tracks")) {
      const json& tracks = doc["tracks"];
      if (!tracks.is_object()) {
        issue("/tracks", "must be an object of per-parameter settings");
      } else {
        for (const auto& [name, value] : tracks.items()) {
          const std::string at = "/tracks/" + pointer_token(name);
          if (name != kLightTrack && model_.find_parameter(name) < 0) {
            issue(at, "unknown parameter '" + name + "'");
            continue;
          }
          animation.tracks[name] = track(value, at);
        }
      }
    }
    if (doc.contains("keyframes")) {
      const json& keys = doc["keyframes"];
      if (!keys.is_array()) {
        issue("/keyframes", "must be an array of key frames");
      } else if (keys.size() > kMaxKeyFrames) {
        issue("/keyframes", "has " + std::to_string(keys.size()) + " key frames, more than the " +
                                std::to_string(kMaxKeyFrames) + " allowed");
      } else {
        std::map<double, size_t> seen;
        for (size_t i = 0; i < keys.size(); ++i) {
          const std::string at = "/keyframes/" + std::to_string(i);
          auto key = keyframe(keys[i], at);
          if (!key) continue;
          const auto [it, inserted] = seen.emplace(key->frame, i);
          if (!inserted) {
            issue(at + "/frame", "duplicate frame " + format_number(key->frame) + " (also /keyframes/" +
                                     std::to_string(it->second) + "/frame)");
            continue;
          }
          animation.keyframes.push_back(std::move(*key));
        }
        std::sort(animation.keyframes.begin(), animation.keyframes.end(),
                  [](const KeyFrame& a, const KeyFrame& b) { return a.frame < b.frame; });
      }
    }
    return animation;
  }

 private:
  const FaceModel& model_;
  std::vector<AnimationIssue>& issues_;
};

Error first_issue(const std::vector<AnimationIssue>& issues) {
  std::string message = (issues[0].pointer.empty() ? "/" : issues[0].pointer) + ": " + issues[0].message;
  if (issues.size() > 1) message += " (and " + std::to_string(issues.size() - 1) + " more)";
  return Error{message};
}

json vec3_json(glm::vec3 v) {
  return json::array({double(v.x), double(v.y), double(v.z)});
}

}  // namespace

Result<Animation> animation_from_json(const json& document, const FaceModel& model,
                                      std::vector<AnimationIssue>* issues) {
  std::vector<AnimationIssue> local;
  std::vector<AnimationIssue>& found = issues ? *issues : local;
  const size_t before = found.size();
  Animation animation = Reader(model, found).document(document);
  if (found.size() > before) return first_issue(std::vector<AnimationIssue>(found.begin() + long(before), found.end()));
  return animation;
}

Result<Animation> parse_animation(std::string_view text, const FaceModel& model, std::vector<AnimationIssue>* issues) {
  json document;
  try {
    document = json::parse(text);
  } catch (const json::parse_error& e) {
    // Line and column of the byte where parsing stopped.
    size_t line = 1, column = 1;
    for (size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    const std::string message = "malformed JSON at line " + std::to_string(line) + ", column " +
                                std::to_string(column) + " (byte " + std::to_string(e.byte) + ")";
    if (issues) issues->push_back({"", message});
    return Error{message};
  } catch (const json::exception& e) {
    // e.g. a number too large for a double ("1e999"): nlohmann reports it as out_of_range.
    std::string what = e.what();
    if (const size_t bracket = what.find("] "); bracket != std::string::npos) what = what.substr(bracket + 2);
    const std::string message = "malformed JSON: " + what;
    if (issues) issues->push_back({"", message});
    return Error{message};
  }
  return animation_from_json(document, model, issues);
}

Result<Animation> load_animation(const std::filesystem::path& file, const FaceModel& model) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Error{"cannot read " + file.string()};
  std::stringstream text;
  text << in.rdbuf();
  auto animation = parse_animation(text.str(), model);
  if (!animation.ok()) return Error{file.string() + ": " + animation.error().message};
  return animation;
}

json animation_to_json(const Animation& animation) {
  json tracks = json::object();
  for (const auto& [name, settings] : animation.tracks) {
    json t = json::object();
    if (settings.interpolation) t["interpolation"] = std::string(interpolation_name(*settings.interpolation));
    if (settings.tension) t["tension"] = *settings.tension;
    tracks[name] = t;
  }
  json keys = json::array();
  for (const KeyFrame& k : animation.keyframes) {
    json key = {{"frame", k.frame}};
    if (!k.name.empty()) key["name"] = k.name;
    json parameters = json::object();
    for (const auto& [name, value] : k.parameters) parameters[name] = value;
    key["parameters"] = parameters;
    if (k.light) key["light"] = {{"position", vec3_json(k.light->position)}, {"color", vec3_json(k.light->color)}};
    keys.push_back(key);
  }
  return json{{"format", "mien-animation"},
              {"version", kAnimationFormatVersion},
              {"fps", animation.fps},
              {"interpolation", std::string(interpolation_name(animation.interpolation))},
              {"tension", animation.tension},
              {"tracks", tracks},
              {"keyframes", keys}};
}

Status save_animation(const Animation& animation, const std::filesystem::path& file) {
  const std::string text = animation_to_json(animation).dump(2) + "\n";
  return write_file(file, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

Result<AnimationClip> AnimationClip::compile(const Animation& animation, const FaceModel& model,
                                             const ParameterValues& base, const Light& base_light) {
  if (base.size() != model.parameters.size()) return Error{"animation: the base parameters have the wrong size"};
  AnimationClip clip;
  clip.fps_ = animation.fps;
  clip.last_frame_ = animation.last_frame();
  clip.base_light_ = base_light;
  auto settings_for = [&](const std::string& name, Track& track) {
    track.interpolation = animation.interpolation;
    track.tension = animation.tension;
    const auto found = animation.tracks.find(name);
    if (found == animation.tracks.end()) return;
    if (found->second.interpolation) track.interpolation = *found->second.interpolation;
    if (found->second.tension) track.tension = *found->second.tension;
  };
  clip.parameters_.resize(model.parameters.size());
  for (size_t p = 0; p < model.parameters.size(); ++p) {
    const Parameter& parameter = model.parameters[p];
    Track& track = clip.parameters_[p];
    settings_for(parameter.name, track);
    track.base = base[p];
    track.min = parameter.min;
    track.max = parameter.max;
    track.hold_tolerance = kHoldTolerance * (parameter.max - parameter.min);
    for (const KeyFrame& key : animation.keyframes) {
      const auto value = key.parameters.find(parameter.name);
      if (value != key.parameters.end()) track.keys.push_back({key.frame, value->second});
    }
  }
  for (size_t c = 0; c < 6; ++c) {
    Track& track = clip.light_[c];
    settings_for(kLightTrack, track);
    track.base = c < 3 ? base_light.position[int(c)] : base_light.color[int(c - 3)];
    track.min = c < 3 ? -kMaxLightCoordinate : 0.0;
    track.max = c < 3 ? kMaxLightCoordinate : 1.0;
    track.hold_tolerance = kHoldTolerance * (track.max - track.min);
    for (const KeyFrame& key : animation.keyframes)
      if (key.light)
        track.keys.push_back({key.frame, c < 3 ? key.light->position[int(c)] : key.light->color[int(c - 3)]});
  }
  return clip;
}

TrackCurve AnimationClip::curve_of(size_t parameter) const {
  const Track& t = parameters_[parameter];
  return TrackCurve{t.keys, t.interpolation, t.tension, t.hold_tolerance};
}

void AnimationClip::sample_into(double frame, SampledFrame& out) const {
  auto value_of = [frame](const Track& t) {
    if (t.keys.empty()) return t.base;
    const double v = TrackCurve{t.keys, t.interpolation, t.tension, t.hold_tolerance}.sample(frame);
    return std::clamp(v, t.min, t.max);
  };
  for (size_t p = 0; p < parameters_.size() && p < out.parameters.size(); ++p)
    out.parameters[p] = value_of(parameters_[p]);
  out.light = base_light_;
  for (int c = 0; c < 3; ++c) {
    out.light.position[c] = float(value_of(light_[size_t(c)]));
    out.light.color[c] = float(value_of(light_[size_t(c + 3)]));
  }
}

SampledFrame AnimationClip::sample(double frame) const {
  SampledFrame out;
  out.parameters.resize(parameters_.size());
  sample_into(frame, out);
  return out;
}

}  // namespace mien
