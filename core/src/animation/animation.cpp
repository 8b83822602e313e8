#include "mien/animation/animation.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "mien/base/file_io.hpp"
#include "mien/speech/prosody.hpp"

namespace mien {

size_t FrameRange::count() const {
  if (!(step > 0.0) || !(to >= from)) return 0;
  return size_t(std::floor((to - from) / step + 1e-9)) + 1;
}
namespace {

using nlohmann::json;

std::string known_interpolations() {
  std::string names;
  for (Interpolation i : {Interpolation::step, Interpolation::linear, Interpolation::bspline, Interpolation::cardinal,
                          Interpolation::cardinal_hold, Interpolation::monotone})
    names += (names.empty() ? "" : ", ") + std::string(interpolation_name(i));
  return names;
}

// The animation document's shape, over a JsonReader; `model` names the parameters and ranges.
class AnimationReader {
 public:
  explicit AnimationReader(const FaceModel& model) : model_(model) {}

  std::optional<Interpolation> interpolation(const JsonReader& value) const {
    const auto name = value.string(kMaxNameLength);
    if (!name) return std::nullopt;
    const auto parsed = parse_interpolation(*name);
    if (!parsed) value.issue("unknown interpolation '" + *name + "' (known: " + known_interpolations() + ")");
    return parsed;
  }

  TrackSettings track(const JsonReader& value) const {
    TrackSettings settings;
    if (!value.object("with 'interpolation' and/or 'tension'")) return settings;
    value.only({"interpolation", "tension"});
    if (value.has("interpolation")) settings.interpolation = interpolation(value["interpolation"]);
    settings.tension = value.optional_number("tension", 0.0, 1.0);
    return settings;
  }

  std::optional<KeyFrame> keyframe(const JsonReader& value) const {
    if (!value.object("{frame, name?, parameters?, tangents?, light?}")) return std::nullopt;
    value.only({"frame", "name", "parameters", "tangents", "light"});
    KeyFrame key;
    const auto frame = value.required_number("frame", 0.0, kMaxFrame);
    if (frame) key.frame = *frame;
    if (const auto name = value.optional_string("name", kMaxKeyNameLength)) key.name = *name;
    if (value.has("parameters")) {
      const JsonReader parameters = value["parameters"];
      if (parameters.object("of parameter values, e.g. {\"jawangle\": 12}")) {
        for (const auto& [name, v] : parameters.members()) {
          const int index = model_.find_parameter(name);
          if (index < 0) {
            v.issue("unknown parameter '" + name + "'");
            continue;
          }
          const Parameter& p = model_.parameters[size_t(index)];
          if (const auto n = v.number(p.min, p.max)) key.parameters[name] = *n;
        }
      }
    }
    if (value.has("tangents")) {
      if (version_ < 7) value["tangents"].issue("needs version 7");
      key.tangents = read_key_tangents(model_, key, value["tangents"]);
    }
    if (value.has("light")) {
      const JsonReader light = value["light"];
      if (light.object("{position, color}")) {
        light.only({"position", "color"});
        std::optional<glm::vec3> position, color;
        if (light.has("position"))
          position = light["position"].vec3(-kMaxLightCoordinate, kMaxLightCoordinate);
        else
          light.issues().push_back({light.pointer() + "/position", "is required"});
        if (light.has("color"))
          color = light["color"].vec3(0.0, 1.0);
        else
          light.issues().push_back({light.pointer() + "/color", "is required"});
        if (position && color) key.light = LightKey{*position, *color};
      }
    }
    return frame ? std::optional<KeyFrame>(std::move(key)) : std::nullopt;
  }

  std::optional<SpeechClip> speech_clip(const JsonReader& value) const {
    if (!value.object("{id, text, voice, rate, pitch, ssml?, start, duration, phonemes}")) return std::nullopt;
    value.only({"id", "source", "audio", "audio_file", "method", "text", "voice", "rate", "pitch", "ssml", "start",
                "duration", "phonemes", "visemes", "end", "prosody", "behaviour", "marks", "expressions"});
    SpeechClip clip;
    bool ok = true;
    if (value.has("source")) {
      const auto source = value["source"].string(kMaxNameLength);
      if (source == "text")
        clip.source = ClipSource::text;
      else if (source == "audio")
        clip.source = ClipSource::audio;
      else if (source == "timings")
        clip.source = ClipSource::timings;
      else if (source)
        value["source"].issue("must be text, audio or timings");
      if (version_ < 3) value["source"].issue("needs version 3");
    }
    if (value.has("audio"))
      if (const auto sha = value["audio"].string(64)) {
        const bool hex = sha->size() == 64 && std::all_of(sha->begin(), sha->end(), [](char c) {
                           return std::isdigit(static_cast<unsigned char>(c)) || (c >= 'a' && c <= 'f');
                         });
        if (hex || sha->empty())
          clip.audio = *sha;
        else
          value["audio"].issue("must be the sound's SHA-256 in lowercase hex");
      }
    if (value.has("method"))
      if (const auto method = value["method"].string(kMaxNameLength)) clip.method = *method;
    if (value.has("audio_file"))
      if (const auto file = value["audio_file"].string(4096)) clip.audio_file = *file;
    auto text = [&](const char* name, size_t max, std::string& into) {
      if (const auto v = value.required_string(name, max))
        into = *v;
      else
        ok = false;
    };
    text("id", kMaxNameLength, clip.id);
    text("text", kMaxSpeechTextBytes, clip.input.text);
    text("voice", kMaxVoiceNameLength, clip.input.voice);
    if (const auto v = value.optional_number("rate", kMinSpeechRate, kMaxSpeechRate)) clip.input.rate = *v;
    if (const auto v = value.optional_number("pitch", kMinSpeechPitch, kMaxSpeechPitch)) clip.input.pitch = *v;
    if (value.has("ssml"))
      if (const auto v = value["ssml"].boolean()) clip.input.ssml = *v;
    if (const auto v = value.required_number("start", 0.0, kMaxFrame))
      clip.start_frame = *v;
    else
      ok = false;
    if (const auto v = value.required_number("duration", 0.0, kMaxClipSeconds))
      clip.duration = *v;
    else
      ok = false;
    if (!value.has("phonemes")) {
      value.issues().push_back({value.pointer() + "/phonemes", "is required"});
      return std::nullopt;
    }
    const JsonReader phonemes = value["phonemes"];
    if (!phonemes.array("of {symbol, start, end}", kMaxPhonemesPerClip)) return std::nullopt;
    double previous = 0.0;
    for (size_t i = 0; i < phonemes.size(); ++i) {
      const JsonReader p = phonemes[i];
      if (!p.object("{symbol, start, end}")) continue;
      p.only({"symbol", "start", "end", "viseme"});
      std::string viseme;
      if (p.has("viseme"))
        if (const auto v = p["viseme"].string(8)) viseme = *v;
      const auto symbol = p.required_string("symbol", 32);
      const auto start = p.required_number("start", 0.0, kMaxClipSeconds);
      const auto end = p.required_number("end", 0.0, kMaxClipSeconds);
      if (!symbol || !start || !end) continue;
      if (*end < *start) p["end"].issue("is before the phoneme's start " + format_number(*start));
      if (*start < previous) p["start"].issue("is before the previous phoneme's start");
      previous = *start;
      clip.phonemes.push_back({*symbol, *start, *end, viseme});
    }
    if (version_ < 6) clip.input.marks = false;  // its text was spoken as written
    if (value.has("marks")) {
      if (version_ < 6) value["marks"].issue("needs version 6");
      if (const auto v = value["marks"].boolean()) clip.input.marks = *v;
    }
    if (value.has("expressions")) {
      if (version_ < 6) value["expressions"].issue("needs version 6");
      clip.expressions = clip_expressions(value["expressions"], clip.duration);
    }
    if (version_ < 5) clip.behaviour.enabled = false;  // it had none
    if (value.has("behaviour")) {
      if (version_ < 5) value["behaviour"].issue("needs version 5");
      clip.behaviour = behaviour(value["behaviour"]);
    }
    if (value.has("prosody")) {
      if (version_ < 5) value["prosody"].issue("needs version 5");
      const JsonReader events = value["prosody"];
      if (events.array("of {kind, start, end, strength}", kMaxProsodyEvents)) {
        for (size_t i = 0; i < events.size(); ++i) {
          const JsonReader e = events[i];
          if (!e.object("{kind, start, end, strength}")) continue;
          e.only({"kind", "start", "end", "strength"});
          ProsodyEvent event;
          const auto kind = e.required_string("kind", 16);
          if (kind == "stress")
            event.kind = ProsodyKind::stress;
          else if (kind == "accent")
            event.kind = ProsodyKind::accent;
          else if (kind == "phrase")
            event.kind = ProsodyKind::phrase;
          else if (kind == "question")
            event.kind = ProsodyKind::question;
          else if (kind)
            e["kind"].issue("must be stress, accent, phrase or question");
          const auto start = e.required_number("start", 0.0, kMaxClipSeconds);
          const auto end = e.required_number("end", 0.0, kMaxClipSeconds);
          const auto strength = e.required_number("strength", 0.0, 1.0);
          if (!kind || !start || !end || !strength) continue;
          if (*end < *start) e["end"].issue("is before the event's start " + format_number(*start));
          event.start = *start;
          event.end = std::max(*start, *end);
          event.strength = *strength;
          clip.prosody.push_back(event);
        }
        std::stable_sort(clip.prosody.begin(), clip.prosody.end(),
                         [](const ProsodyEvent& a, const ProsodyEvent& b) { return a.start < b.start; });
      }
    }
    return ok ? std::optional<SpeechClip>(std::move(clip)) : std::nullopt;
  }

  // [{name, intensity, start, end, parameters: {name: value}}], in start order, not overlapping.
  std::vector<ClipExpression> clip_expressions(const JsonReader& list, double duration) const {
    std::vector<ClipExpression> out;
    if (!list.array("of {name, intensity, start, end, parameters}", kMaxClipExpressions)) return out;
    double previous_end = 0.0;
    for (size_t i = 0; i < list.size(); ++i) {
      const JsonReader e = list[i];
      if (!e.object("{name, intensity, start, end, parameters}")) continue;
      e.only({"name", "intensity", "start", "end", "parameters"});
      const auto name = e.required_string("name", kMaxMarkNameLength);
      const auto intensity = e.required_number("intensity", 0.0, kMaxMarkIntensity);
      const auto start = e.required_number("start", 0.0, kMaxClipSeconds);
      const auto end = e.required_number("end", 0.0, kMaxClipSeconds);
      if (!e.has("parameters")) e.issues().push_back({e.pointer() + "/parameters", "is required"});
      NamedValues parameters;
      if (e.has("parameters") && e["parameters"].object("of parameter values, e.g. {\"smile\": 0.8}"))
        for (const auto& [parameter, value] : e["parameters"].members()) {
          const int index = model_.find_parameter(parameter);
          if (index < 0) {
            value.issue("unknown parameter '" + parameter + "'");
            continue;
          }
          const Parameter& p = model_.parameters[size_t(index)];
          if (const auto v = value.number(p.min, p.max)) parameters.emplace_back(parameter, *v);
        }
      if (!name || !intensity || !start || !end) continue;
      if (*end <= *start) e["end"].issue("is not after the expression's start " + format_number(*start));
      if (*start < previous_end) e["start"].issue("is before the previous expression's end");
      if (*end > duration + 1e-6) e["end"].issue("is past the clip's duration " + format_number(duration));
      previous_end = *end;
      out.push_back({*name, *intensity, *start, *end, std::move(parameters)});
    }
    return out;
  }

  Animation document(const JsonReader& doc) const {
    Animation animation;
    if (!doc.object("(an animation document: {format, version, keyframes, ...})")) return animation;
    doc.only(
        {"format", "version", "fps", "interpolation", "tension", "tracks", "keyframes", "speech", "idle", "behaviour"});
    if (!doc.has("format"))
      doc.issues().push_back({"/format", "is required (\"mien-animation\")"});
    else if (doc.value()["format"] != "mien-animation")
      doc["format"].issue("must be \"mien-animation\"");
    if (!doc.has("version")) {
      doc.issues().push_back({"/version", "is required (" + std::to_string(kAnimationFormatVersion) + ")"});
    } else if (!doc.value()["version"].is_number_integer() || doc.value()["version"].get<int64_t>() < 1 ||
               doc.value()["version"].get<int64_t>() > kAnimationFormatVersion) {
      doc["version"].issue("unsupported version " + doc.value()["version"].dump() + " (this Mien reads versions 1.." +
                           std::to_string(kAnimationFormatVersion) + ")");
    } else {
      version_ = int(doc.value()["version"].get<int64_t>());
      if (version_ < 2 && doc.has("speech")) doc["speech"].issue("needs version 2");
      if (version_ < 4 && doc.has("idle")) doc["idle"].issue("needs version 4");
      if (version_ < 5 && doc.has("behaviour")) doc["behaviour"].issue("needs version 5");
    }
    if (const auto fps = doc.optional_number("fps", kMinFps, kMaxFps)) animation.fps = *fps;
    if (doc.has("interpolation"))
      if (const auto i = interpolation(doc["interpolation"])) animation.interpolation = *i;
    if (const auto t = doc.optional_number("tension", 0.0, 1.0)) animation.tension = *t;
    if (doc.has("tracks")) {
      const JsonReader tracks = doc["tracks"];
      if (tracks.object("of per-parameter settings")) {
        for (const auto& [name, value] : tracks.members()) {
          if (name != kLightTrack && model_.find_parameter(name) < 0) {
            value.issue("unknown parameter '" + name + "'");
            continue;
          }
          animation.tracks[name] = track(value);
        }
      }
    }
    if (doc.has("keyframes")) {
      const JsonReader keys = doc["keyframes"];
      if (keys.array("of key frames", kMaxKeyFrames)) {
        std::map<double, size_t> seen;
        for (size_t i = 0; i < keys.size(); ++i) {
          auto key = keyframe(keys[i]);
          if (!key) continue;
          const auto [it, inserted] = seen.emplace(key->frame, i);
          if (!inserted) {
            keys[i]["frame"].issue("duplicate frame " + format_number(key->frame) + " (also /keyframes/" +
                                   std::to_string(it->second) + "/frame)");
            continue;
          }
          animation.keyframes.push_back(std::move(*key));
        }
        std::sort(animation.keyframes.begin(), animation.keyframes.end(),
                  [](const KeyFrame& a, const KeyFrame& b) { return a.frame < b.frame; });
      }
    }
    if (doc.has("speech")) {
      const JsonReader clips = doc["speech"];
      if (clips.array("of speech clips", kMaxSpeechClips)) {
        for (size_t i = 0; i < clips.size(); ++i)
          if (auto clip = speech_clip(clips[i])) animation.speech.push_back(std::move(*clip));
        check_speech_clips(animation.speech, animation.fps, doc.issues());
        std::sort(animation.speech.begin(), animation.speech.end(),
                  [](const SpeechClip& a, const SpeechClip& b) { return a.start_frame < b.start_frame; });
      }
    }
    if (doc.has("idle")) animation.idle = idle(doc["idle"]);
    if (doc.has("behaviour")) animation.behaviour = behaviour(doc["behaviour"]);
    return animation;
  }

 public:
  static BehaviourSettings behaviour(const JsonReader& value) {
    BehaviourSettings settings;
    if (!value.object("{enabled?, amount?, seed?}")) return settings;
    value.only({"enabled", "amount", "seed"});
    if (value.has("enabled"))
      if (const auto on = value["enabled"].boolean()) settings.enabled = *on;
    if (value.has("seed"))
      if (const auto seed = value["seed"].whole_number(0, int64_t(UINT32_MAX))) settings.seed = uint32_t(*seed);
    if (const auto amount = value.optional_number("amount", 0.0, kMaxBehaviourAmount)) settings.amount = *amount;
    return settings;
  }

  static IdleSettings idle(const JsonReader& value) {
    IdleSettings settings;
    if (!value.object("{enabled?, seed?, amount?}")) return settings;
    value.only({"enabled", "seed", "amount"});
    if (value.has("enabled"))
      if (const auto on = value["enabled"].boolean()) settings.enabled = *on;
    if (value.has("seed"))
      if (const auto seed = value["seed"].whole_number(0, int64_t(UINT32_MAX))) settings.seed = uint32_t(*seed);
    if (const auto amount = value.optional_number("amount", 0.0, kMaxIdleAmount)) settings.amount = *amount;
    return settings;
  }

 private:
  mutable int version_ = kAnimationFormatVersion;  // the document's, once read
  const FaceModel& model_;
};

json vec3_json(glm::vec3 v) {
  return json::array({double(v.x), double(v.y), double(v.z)});
}

}  // namespace

void check_speech_clips(const std::vector<SpeechClip>& clips, double fps, InputIssues& issues) {
  std::vector<size_t> order(clips.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return clips[a].start_frame < clips[b].start_frame; });
  std::map<std::string, size_t> ids;
  for (size_t i = 0; i < clips.size(); ++i) {
    const auto [it, inserted] = ids.emplace(clips[i].id, i);
    if (!inserted)
      issues.push_back({"/speech/" + std::to_string(i) + "/id",
                        "duplicate id '" + clips[i].id + "' (also /speech/" + std::to_string(it->second) + ")"});
  }
  for (size_t k = 1; k < order.size(); ++k) {
    const SpeechClip &before = clips[order[k - 1]], &after = clips[order[k]];
    if (after.start_frame < before.end_frame(fps) - 1e-6)
      issues.push_back({"/speech/" + std::to_string(order[k]) + "/start",
                        "frame " + format_number(after.start_frame) + " overlaps clip '" + before.id +
                            "', which speaks until frame " + format_number(before.end_frame(fps))});
  }
}

double Animation::last_frame() const {
  double last = keyframes.empty() ? 0.0 : keyframes.back().frame;
  for (const SpeechClip& clip : speech) last = std::max(last, clip.end_frame(fps));
  // Idle life alone has no end of its own: it runs kIdleOnlySeconds.
  if (idle.enabled && last <= 0.0) last = kIdleOnlySeconds * fps;
  return last;
}

double Animation::end_of_speech() const {
  double end = 0.0;
  for (const SpeechClip& clip : speech) end = std::max(end, clip.end_frame(fps));
  return end;
}

const SpeechClip* Animation::find_clip(std::string_view id) const {
  for (const SpeechClip& clip : speech)
    if (clip.id == id) return &clip;
  return nullptr;
}

json behaviour_settings_json(const BehaviourSettings& settings) {
  return {{"enabled", settings.enabled}, {"amount", settings.amount}, {"seed", settings.seed}};
}

Result<BehaviourSettings> behaviour_settings_from_json(const json& value, const std::string& pointer,
                                                       InputIssues& issues) {
  const size_t before = issues.size();
  const JsonReader reader(value, issues, pointer);
  BehaviourSettings settings = AnimationReader::behaviour(reader);
  if (issues.size() > before) return issues_error({issues.begin() + long(before), issues.end()});
  return settings;
}

json speech_clip_to_json(const SpeechClip& clip) {
  json phonemes = json::array();
  for (const TimedPhoneme& p : clip.phonemes) {
    json entry = {{"symbol", p.symbol}, {"start", p.start}, {"end", p.end}};
    if (!p.viseme.empty()) entry["viseme"] = p.viseme;
    phonemes.push_back(std::move(entry));
  }
  json out{{"id", clip.id},
           {"text", clip.input.text},
           {"voice", clip.input.voice},
           {"rate", clip.input.rate},
           {"pitch", clip.input.pitch},
           {"ssml", clip.input.ssml},
           {"start", clip.start_frame},
           {"duration", clip.duration},
           {"phonemes", phonemes}};
  json prosody = json::array();
  for (const ProsodyEvent& e : clip.prosody)
    prosody.push_back(
        {{"kind", prosody_kind_name(e.kind)}, {"start", e.start}, {"end", e.end}, {"strength", e.strength}});
  out["prosody"] = std::move(prosody);
  out["behaviour"] = behaviour_settings_json(clip.behaviour);
  out["marks"] = clip.input.marks;
  json expressions = json::array();
  for (const ClipExpression& e : clip.expressions) {
    json parameters = json::object();
    for (const auto& [name, value] : e.parameters) parameters[name] = value;
    expressions.push_back({{"name", e.name},
                           {"intensity", e.intensity},
                           {"start", e.start},
                           {"end", e.end},
                           {"parameters", std::move(parameters)}});
  }
  out["expressions"] = std::move(expressions);
  if (clip.source != ClipSource::text) {
    out["source"] = clip_source_name(clip.source);
    out["audio"] = clip.audio;
    out["method"] = clip.method;
    if (!clip.audio_file.empty()) out["audio_file"] = clip.audio_file;
  }
  return out;
}

std::map<std::string, double> read_key_tangents(const FaceModel& model, const KeyFrame& key, const JsonReader& value) {
  std::map<std::string, double> tangents;
  if (!value.object("of slopes (value per frame) by parameter, e.g. {\"jawangle\": 0.8}")) return tangents;
  for (const auto& [name, v] : value.members()) {
    const int index = model.find_parameter(name);
    if (index < 0) {
      v.issue("unknown parameter '" + name + "'");
      continue;
    }
    if (!key.parameters.contains(name)) {
      v.issue("the key frame does not hold " + name + ": a tangent is set where its curve has a key");
      continue;
    }
    const Parameter& p = model.parameters[size_t(index)];
    const double most = p.max - p.min;
    if (const auto slope = v.number(-most, most)) tangents[name] = *slope;
  }
  return tangents;
}

Result<Animation> animation_from_json(const json& document, const FaceModel& model, InputIssues* issues) {
  InputIssues local;
  InputIssues& found = issues ? *issues : local;
  const size_t before = found.size();
  Animation animation = AnimationReader(model).document(JsonReader(document, found));
  if (found.size() > before) return issues_error(found, before);
  return animation;
}

Result<Animation> parse_animation(std::string_view text, const FaceModel& model, InputIssues* issues) {
  InputIssues local;
  InputIssues& found = issues ? *issues : local;
  const size_t before = found.size();
  const auto document = parse_json(text, found);
  if (!document) return issues_error(found, before);
  return animation_from_json(*document, model, issues ? issues : &local);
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
    if (!k.tangents.empty()) key["tangents"] = k.tangents;
    if (k.light) key["light"] = {{"position", vec3_json(k.light->position)}, {"color", vec3_json(k.light->color)}};
    keys.push_back(key);
  }
  json speech = json::array();
  for (const SpeechClip& clip : animation.speech) speech.push_back(speech_clip_to_json(clip));
  return json{
      {"format", "mien-animation"},
      {"version", kAnimationFormatVersion},
      {"fps", animation.fps},
      {"interpolation", std::string(interpolation_name(animation.interpolation))},
      {"tension", animation.tension},
      {"tracks", tracks},
      {"keyframes", keys},
      {"speech", speech},
      {"idle", {{"enabled", animation.idle.enabled}, {"seed", animation.idle.seed}, {"amount", animation.idle.amount}}},
      {"behaviour", behaviour_settings_json(animation.behaviour)}};
}

Status save_animation(const Animation& animation, const std::filesystem::path& file) {
  const std::string text = animation_to_json(animation).dump(2) + "\n";
  return write_file(file, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

Result<AnimationClip> AnimationClip::compile(const Animation& animation, const FaceModel& model,
                                             const ParameterValues& base, const Light& base_light,
                                             const LipSync* lipsync) {
  if (base.size() != model.parameters.size()) return Error{"animation: the base parameters have the wrong size"};
  std::shared_ptr<const LipSync> shared;
  if (!animation.speech.empty() && lipsync == nullptr) {
    shared = LipSync::shared(model);
    lipsync = shared.get();
    if (lipsync == nullptr) return Error{"animation: this face has no speech rig (visemes.json) for its speech clips"};
  }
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
      if (value == key.parameters.end()) continue;
      const auto tangent = key.tangents.find(parameter.name);
      track.keys.push_back({key.frame, value->second,
                            tangent == key.tangents.end() ? std::nullopt : std::optional<double>(tangent->second)});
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
  // Tangents once here, not at every sample.
  for (Track& track : clip.parameters_)
    track.tangents = TrackCurve{track.keys, track.interpolation, track.tension, track.hold_tolerance}.tangents();
  for (Track& track : clip.light_)
    track.tangents = TrackCurve{track.keys, track.interpolation, track.tension, track.hold_tolerance}.tangents();
  if (!animation.speech.empty()) {
    std::vector<ClipMouth> mouths;
    for (const SpeechClip& speech : animation.speech) mouths.push_back(lipsync->mouth(speech, animation.fps));
    clip.speech_ = SpeechLayer(std::move(mouths), animation.fps, model);
    clip.feeling_ = FeelingLayer::build(model, animation.speech, animation.fps);
  }
  std::vector<bool> keyed(model.parameters.size());
  for (size_t p = 0; p < keyed.size(); ++p) keyed[p] = !clip.parameters_[p].keys.empty();
  if (!animation.speech.empty())
    clip.behaviour_ = BehaviourLayer::build(model, animation.speech, animation.behaviour, animation.fps, keyed);
  if (animation.idle.enabled) {
    std::vector<std::pair<double, double>> speaking;
    for (const SpeechClip& speech : animation.speech)
      speaking.emplace_back(speech.start_frame / animation.fps, speech.end_frame(animation.fps) / animation.fps);
    clip.idle_ = IdleLayer::build(model, animation.idle, animation.fps, clip.last_frame_ / animation.fps, keyed,
                                  speaking, clip.behaviour_.spans());
  }
  return clip;
}

TrackCurve AnimationClip::curve_of(size_t parameter) const {
  const Track& t = parameters_[parameter];
  return TrackCurve{t.keys, t.interpolation, t.tension, t.hold_tolerance, t.tangents};
}

void AnimationClip::sample_into(double frame, SampledFrame& out) const {
  auto value_of = [frame](const Track& t) {
    if (t.keys.empty()) return t.base;
    const double v = TrackCurve{t.keys, t.interpolation, t.tension, t.hold_tolerance, t.tangents}.sample(frame);
    return std::clamp(v, t.min, t.max);
  };
  for (size_t p = 0; p < parameters_.size() && p < out.parameters.size(); ++p)
    out.parameters[p] = value_of(parameters_[p]);
  if (!feeling_.empty()) feeling_.apply(frame, out.parameters);
  if (!speech_.empty()) speech_.apply(frame, out.parameters);
  behaviour_.apply(frame, out.parameters);
  idle_.apply(frame, out.parameters);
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
