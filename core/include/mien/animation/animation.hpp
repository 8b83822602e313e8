// Key-frame animation: key frames hold values for some parameters and optionally
// the light; every parameter's curve passes through the keys that hold it, interpolated per
// track (mien/animation/interpolation.hpp). A parameter no key holds keeps its base value.
//
// `Animation` is the editable form (what the file stores); `AnimationClip` is the immutable
// runtime form compiled from it for one model, which samples any real frame without allocating
// (ozz-animation's offline/runtime split).
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "mien/animation/behaviour.hpp"
#include "mien/animation/feeling.hpp"
#include "mien/animation/idle.hpp"
#include "mien/animation/interpolation.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/base/error.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/model/face_model.hpp"
#include "mien/model/parameters.hpp"
#include "mien/model/scene.hpp"
#include "mien/speech/speech.hpp"

namespace mien {

inline constexpr double kMinFps = 1.0;
inline constexpr double kMaxFps = 120.0;
inline constexpr double kDefaultFps = 25.0;
inline constexpr size_t kMaxKeyFrames = 10000;
// The last frame a key may sit at: over 9 hours at 30 fps, far past any clip, and small enough
// that frame arithmetic (sampling steps, export ranges) stays exact in a double.
inline constexpr double kMaxFrame = 1e6;
inline constexpr size_t kMaxKeyNameLength = 128;  // a key frame's name, in bytes
inline constexpr size_t kMaxNameLength = 64;      // interpolation, mode and similar names
// Version 2 adds speech clips, version 3 clips from recorded audio and timing files (their
// source, sound and method, and phonemes that carry a viseme), version 4 idle life; older files
// still load. Version 5 adds the speaker's behaviour (each clip's prosody and behaviour settings,
// the animation's behaviour); clips of older files keep theirs off. Version 6 adds the feeling
// a clip's text chose (its expressions, and `marks`); clips of older files speak their text as
// written. Version 7 adds tangents set at key frames (`tangents`: a slope per parameter).
inline constexpr int kAnimationFormatVersion = 7;
inline constexpr size_t kMaxPhonemesPerClip = 50000;
// How long an animation that has idle life and nothing else runs by default (playback, exports):
// long enough to see several blinks and gaze shifts, short enough to prefetch in the editor.
inline constexpr double kIdleOnlySeconds = 10.0;

struct LightKey {
  glm::vec3 position{0.0f};
  glm::vec3 color{1.0f};

  bool operator==(const LightKey&) const = default;
};

struct KeyFrame {
  double frame = 0.0;
  std::string name;
  std::map<std::string, double> parameters;  // the parameters this key holds
  std::optional<LightKey> light;
  // Slopes (value per frame) set for some of them: the curve leaves the key at that slope when
  // its interpolation is a cardinal or monotone one (has_tangents), and ignores it otherwise.
  std::map<std::string, double> tangents = {};

  bool operator==(const KeyFrame&) const = default;
};

struct TrackSettings {
  std::optional<Interpolation> interpolation;
  std::optional<double> tension;

  bool operator==(const TrackSettings&) const = default;
};

// The track name that sets the light's interpolation (position and colour together).
inline constexpr const char* kLightTrack = "light";

struct Animation {
  double fps = kDefaultFps;
  Interpolation interpolation = Interpolation::cardinal_hold;
  double tension = kDefaultTension;
  std::map<std::string, TrackSettings> tracks;  // per-parameter (or "light") overrides
  std::vector<KeyFrame> keyframes;              // strictly increasing frames
  std::vector<SpeechClip> speech;               // in time order, never overlapping
  IdleSettings idle;                            // blinks, gaze, head drift, breathing (mien/animation/idle.hpp)
  BehaviourSettings behaviour;                  // the speaker's face for every clip (mien/animation/behaviour.hpp)

  bool operator==(const Animation&) const = default;
  // The last key's frame, or the end of the last speech clip if later (0 without either; with
  // idle life alone, kIdleOnlySeconds): where playback and exports end by default.
  double last_frame() const;
  // Where a new clip goes by default: after the last one, else at frame 0.
  double end_of_speech() const;
  const SpeechClip* find_clip(std::string_view id) const;
};

// A tangent's slope is at most the parameter's whole range per frame, either way.
// Reads `tangents` ({parameter: slope}) for `key`, whose parameters are read: each must be one
// the key holds. Issues point below `value`'s pointer.
std::map<std::string, double> read_key_tangents(const FaceModel& model, const KeyFrame& key, const JsonReader& value);

// Checks clips against each other and the animation: unique ids, no overlaps (issues point at
// /speech/N/...). animation_from_json runs it; so do the speech routes before adding a clip.
void check_speech_clips(const std::vector<SpeechClip>& clips, double fps, InputIssues& issues);

// Reads the strict, versioned JSON form; every issue found goes to `issues` (when given) and
// the first one is the Error's message: "/keyframes/2/parameters/jawangle: value 40 is outside
// its range 0..25".
Result<Animation> animation_from_json(const nlohmann::json& document, const FaceModel& model,
                                      InputIssues* issues = nullptr);
// The same from text; malformed JSON is reported with its line and column.
Result<Animation> parse_animation(std::string_view text, const FaceModel& model, InputIssues* issues = nullptr);
Result<Animation> load_animation(const std::filesystem::path& file, const FaceModel& model);
nlohmann::json animation_to_json(const Animation& animation);
// One clip as the file stores it: {id, text, voice, rate, pitch, ssml, start, duration, phonemes,
// prosody, behaviour}.
nlohmann::json speech_clip_to_json(const SpeechClip& clip);
// A behaviour's settings {enabled, amount, seed}, as clips, animations and requests give them;
// issues point below `pointer`.
nlohmann::json behaviour_settings_json(const BehaviourSettings& settings);
Result<BehaviourSettings> behaviour_settings_from_json(const nlohmann::json& value, const std::string& pointer,
                                                       InputIssues& issues);
Status save_animation(const Animation& animation, const std::filesystem::path& file);

struct SampledFrame {
  ParameterValues parameters;
  Light light;
};

// The frames from `from` to `to` every `step` (all in the animation's frames): what an export,
// a sampled curve, a clip of meshes and an ARKit take go through. `to` is included when a whole
// number of steps reaches it (within rounding: 0..1 by 0.1 is 11 frames).
struct FrameRange {
  double from = 0.0, to = 0.0, step = 1.0;

  // 0 when `to` is before `from` or the step is not positive.
  size_t count() const;
  double frame(size_t i) const { return from + double(i) * step; }
};

class AnimationClip {
 public:
  // Compiles `animation` for `model`; `base` and `base_light` are what tracks without keys hold.
  // Speech clips layer over the keys (mien/animation/lipsync.hpp) with `lipsync`, or the model's shared
  // rig when it is null.
  static Result<AnimationClip> compile(const Animation& animation, const FaceModel& model, const ParameterValues& base,
                                       const Light& base_light, const LipSync* lipsync = nullptr);

  // Samples at any real frame (before the first key: the first; after the last: the last),
  // clamped to each parameter's range. `out.parameters` must have one slot per parameter.
  void sample_into(double frame, SampledFrame& out) const;
  SampledFrame sample(double frame) const;

  double fps() const { return fps_; }
  double last_frame() const { return last_frame_; }
  size_t parameter_count() const { return parameters_.size(); }
  // The keys of one parameter's track (empty when no key holds it), for plots and editors.
  const std::vector<Key>& keys_of(size_t parameter) const { return parameters_[parameter].keys; }
  TrackCurve curve_of(size_t parameter) const;
  const SpeechLayer& speech() const { return speech_; }
  const BehaviourLayer& behaviour() const { return behaviour_; }
  const FeelingLayer& feeling() const { return feeling_; }
  const IdleLayer& idle() const { return idle_; }

 private:
  struct Track {
    std::vector<Key> keys;
    std::vector<double> tangents;  // TrackCurve::tangents(), precomputed
    Interpolation interpolation = Interpolation::cardinal_hold;
    double tension = kDefaultTension;
    double hold_tolerance = 0.0;
    double base = 0.0;
    double min = 0.0, max = 0.0;
  };
  std::vector<Track> parameters_;
  std::array<Track, 6> light_;  // position x, y, z; colour r, g, b
  Light base_light_;
  FeelingLayer feeling_;
  SpeechLayer speech_;
  BehaviourLayer behaviour_;
  IdleLayer idle_;
  double fps_ = kDefaultFps;
  double last_frame_ = 0.0;
};

}  // namespace mien
