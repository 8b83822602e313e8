// The parts of a session that the API's requests and answers share (schema_parts.hpp): its
// parameters, scene, key frames, speech clips and animation. Bounds come from the same named
// constants the readers check.
#include "http/schema_parts.hpp"

#include "mien/animation/animation.hpp"
#include "mien/animation/idle.hpp"
#include "mien/model/scene.hpp"
#include "mien/speech/speech.hpp"
#include "mien/speech/text_marks.hpp"
#include "sessions/session.hpp"

namespace mien::http::schemas {

// The parameter values of `model`; with `all_required`, every parameter (as answers give).
json parameters(const FaceModel& model, bool all_required) {
  json properties = json::object();
  std::vector<std::string> names;
  for (const Parameter& p : model.parameters) {
    json s = number(p.min, p.max);
    s["description"] = p.label + (p.unit.empty() ? "" : " (" + p.unit + ")");
    properties[p.name] = s;
    names.push_back(p.name);
  }
  json o = object(properties, all_required ? names : std::vector<std::string>{},
                  "Parameter values by name; each within its range");
  if (!all_required) o["examples"] = json::array({{{"jawangle", 12}, {"smile", 0.5}}});
  return o;
}

json scene(bool all_required) {
  const auto required = [&](std::vector<std::string> names) {
    return all_required ? names : std::vector<std::string>{};
  };
  json mode = mode_enum();
  mode["description"] = kModesDescription;
  return object(
      {{"mode", mode},
       {"camera", object({{"azimuth", number(-kMaxCameraAzimuth, kMaxCameraAzimuth)},
                          {"elevation", number(-kMaxCameraElevation, kMaxCameraElevation)},
                          {"framing", framing_enum()},
                          {"zoom", number(kMinCameraZoom, kMaxCameraZoom)}},
                         required({"azimuth", "elevation", "framing", "zoom"}),
                         "Degrees the camera orbits the head: azimuth about the vertical (+ toward the subject's "
                         "left), elevation (+ from above, − from below the chin); 0, 0 is the front. Framing: how "
                         "close it stands; zoom scales what it shows (2 shows half as much, 0.5 twice as much; 1 "
                         "by default)")},
       {"light", object({{"position", vec3(-kMaxLightCoordinate, kMaxLightCoordinate)},
                         {"color", vec3(0, 1)},
                         {"ambient", number(0, 1)}},
                        required({"position", "color", "ambient"}), "Position in model centimetres; colour in 0..1")},
       {"material",
        object({{"diffuse", vec3(0, 1)}, {"specular", vec3(0, 1)}, {"shininess", number(kMinShininess, kMaxShininess)}},
               required({"diffuse", "specular", "shininess"}))},
       {"background", {{"oneOf", json::array({vec3(0, 1), {{"const", "transparent"}}})}}}},
      required({"mode", "camera", "light", "material", "background"}));
}

json light_key() {
  return object({{"position", vec3(-kMaxLightCoordinate, kMaxLightCoordinate)}, {"color", vec3(0, 1)}},
                {"position", "color"});
}

// Slopes set at a key frame, by parameter (each one the key holds).
json key_tangents() {
  return {{"type", "object"},
          {"additionalProperties", {{"type", "number"}}},
          {"description",
           "Slopes (value per frame) set at this key, by parameter: the cardinal, cardinal-hold and monotone curves "
           "leave the key at that slope instead of their own; each at most the parameter's range per frame"}};
}

json keyframe(const FaceModel& model) {
  return object({{"frame", number(0, kMaxFrame)},
                 {"name", string(kMaxKeyNameLength)},
                 {"parameters", parameters(model, false)},
                 {"tangents", key_tangents()},
                 {"light", light_key()}},
                {"frame"});
}

json timed_phoneme() {
  return object({{"symbol", {{"type", "string"}, {"maxLength", 32}, {"description", "IPA; empty for a pause"}}},
                 {"start", number(0, kMaxClipSeconds)},
                 {"end", number(0, kMaxClipSeconds)},
                 {"viseme",
                  {{"type", "string"},
                   {"maxLength", 32},
                   {"description", "The viseme it shows, when a timing file named the shape"}}}},
                {"symbol", "start", "end"}, "Seconds from the start of the utterance");
}

// A speech clip as the animation file stores it (docs/speech.md).
json stored_speech_clip() {
  return object(
      {{"id", string(kMaxNameLength)},
       {"text", string(kMaxSpeechTextBytes)},
       {"voice", string(kMaxVoiceNameLength)},
       {"rate", number(kMinSpeechRate, kMaxSpeechRate)},
       {"pitch", number(kMinSpeechPitch, kMaxSpeechPitch)},
       {"ssml", {{"type", "boolean"}}},
       {"start", number(0, kMaxFrame)},
       {"duration", number(0, kMaxClipSeconds)},
       {"phonemes", {{"type", "array"}, {"items", timed_phoneme()}, {"maxItems", kMaxPhonemesPerClip}}},
       {"source", enumeration({"text", "audio", "timings"})},
       {"audio",
        {{"type", "string"},
         {"description", "audio, timings: the recording's SHA-256 in hex (\"\" for a timing file without sound)"}}},
       {"method",
        {{"type", "string"},
         {"description", "audio: aligned (to the transcript) or recognised; timings: the file's format"}}},
       {"audio_file",
        {{"type", "string"}, {"description", "The command line's: the recording's file, beside the animation file"}}},
       {"prosody", prosody_events()},
       {"behaviour", behaviour_settings(false)},
       {"marks",
        {{"type", "boolean"},
         {"description",
          "Whether [marks], emoji and <mien:expression> in the text chose expressions and were left "
          "unspoken (default true; false for clips of files before version 6)"}}},
       {"expressions", clip_expressions()}},
      {"id", "text", "voice", "start", "duration", "phonemes"},
      "An utterance: its inputs (to rebuild the audio, or the recording's hash) and its timed phonemes (to rebuild "
      "the mouth)");
}

// The speaker's face (docs/speech.md, "A speaker's face"): brows, head, gaze and blinks from a
// clip's prosody.
json behaviour_settings(bool as_answered) {
  return object({{"enabled", {{"type", "boolean"}}},
                 {"amount", number(0, kMaxBehaviourAmount)},
                 {"seed", {{"type", "integer"}, {"minimum", 0}, {"maximum", int64_t(UINT32_MAX)}}}},
                as_answered ? std::vector<std::string>{"enabled", "amount", "seed"} : std::vector<std::string>{},
                "The speaker's face: brows on pitch accents and questions, nods on stressed syllables and phrase "
                "ends, gaze away as an utterance starts, blinks at pauses; seeded. amount scales the motions (1: "
                "the published sizes, 0 none); on an animation it applies to every clip (both must be enabled)");
}

// Feeling in the text (docs/speech.md): the expressions a clip's marks chose.
json clip_expressions() {
  return {{"type", "array"},
          {"maxItems", kMaxClipExpressions},
          {"items", object({{"name", string(kMaxMarkNameLength)},
                            {"intensity", number(0, kMaxMarkIntensity)},
                            {"start", number(0, kMaxClipSeconds)},
                            {"end", number(0, kMaxClipSeconds)},
                            {"parameters", {{"type", "object"}, {"additionalProperties", {{"type", "number"}}}}}},
                           {"name", "intensity", "start", "end", "parameters"})},
          {"description",
           "The expressions the text's marks chose, in seconds from the clip's start, with the values (where they "
           "differ from neutral) they had when the clip was made; blended over the face under the speech"}};
}

json unknown_marks() {
  return {{"type", "array"},
          {"items", object({{"mark", {{"type", "string"}}},
                            {"at", {{"type", "integer"}, {"minimum", 0}}},
                            {"reason", {{"type", "string"}}}},
                           {"mark", "at", "reason"})},
          {"description",
           "Marks in the text that chose nothing (an unknown name, element or emoji, a bad intensity), with the byte "
           "they stand at; none of them was spoken"}};
}

json prosody_events() {
  return {{"type", "array"},
          {"maxItems", kMaxProsodyEvents},
          {"items", object({{"kind", enumeration({"stress", "accent", "phrase", "question"})},
                            {"start", number(0, kMaxClipSeconds)},
                            {"end", number(0, kMaxClipSeconds)},
                            {"strength", number(0, 1)}},
                           {"kind", "start", "end", "strength"})},
          {"description",
           "The clip's prosody, found when it was made: stressed syllables, pitch accents, phrase breaks and "
           "questions' rises, in seconds from the clip's start"}};
}

// Idle life (docs/animation.md): blinks, gaze, head drift and breathing over the curves.
json idle_settings(bool as_answered) {
  return object({{"enabled", {{"type", "boolean"}}},
                 {"seed", {{"type", "integer"}, {"minimum", 0}, {"maximum", int64_t(UINT32_MAX)}}},
                 {"amount", number(0, kMaxIdleAmount)}},
                as_answered ? std::vector<std::string>{"enabled", "seed", "amount"} : std::vector<std::string>{},
                "Idle life: blinks, saccades and fixations, a slight drift of the head and breathing, the same for a "
                "seed; it leaves keyed parameters and the mouth alone. amount scales the motions (1: the published "
                "numbers)");
}

// The animation file (docs/animation.md). Answers always hold every field.
json animation(const FaceModel& model, bool as_answered) {
  json track_names = json::array({kLightTrack});
  for (const Parameter& p : model.parameters) track_names.push_back(p.name);
  json tracks = {
      {"type", "object"},
      {"propertyNames", {{"enum", track_names}}},
      {"additionalProperties", object({{"interpolation", interpolation_enum()}, {"tension", number(0, 1)}})}};
  json keys = {{"type", "array"}, {"items", keyframe(model)}, {"maxItems", kMaxKeyFrames}};
  std::vector<std::string> required = {"format", "version"};
  if (as_answered)
    required = {"format", "version",   "fps",    "interpolation", "tension",
                "tracks", "keyframes", "speech", "idle",          "behaviour"};
  json version = as_answered ? json{{"const", kAnimationFormatVersion}}
                             : json{{"type", "integer"}, {"minimum", 1}, {"maximum", kAnimationFormatVersion}};
  json a = object({{"format", {{"const", "mien-animation"}}},
                   {"version", version},
                   {"fps", number(kMinFps, kMaxFps)},
                   {"interpolation", interpolation_enum()},
                   {"tension", number(0, 1)},
                   {"tracks", tracks},
                   {"keyframes", keys},
                   {"speech", {{"type", "array"}, {"items", stored_speech_clip()}, {"maxItems", kMaxSpeechClips}}},
                   {"idle", idle_settings(as_answered)},
                   {"behaviour", behaviour_settings(as_answered)}},
                  required,
                  "A key-frame animation with speech, idle life and the speaker's face (the mien-animation file "
                  "format, version 6; older versions still load: 1 without speech, 2 without recorded speech, 3 "
                  "without idle life, 4 without the speaker's behaviour, which their clips keep off, 5 without the "
                  "feeling of the text's marks, whose clips speak their text as written)");
  if (!as_answered)
    a["examples"] = json::array({{{"format", "mien-animation"},
                                  {"version", 1},
                                  {"fps", 25},
                                  {"interpolation", "cardinal-hold"},
                                  {"keyframes", json::array({{{"frame", 0}, {"parameters", {{"jawangle", 0}}}},
                                                             {{"frame", 12}, {"parameters", {{"jawangle", 18}}}}})}}});
  return a;
}

// A key frame in a request: the frame, and what the key holds (default: every current parameter).
json keyframe_input(const FaceModel& model, bool frame_required) {
  json light = {{"oneOf", json::array({{{"type", "boolean"}},
                                       object({{"position", vec3(-kMaxLightCoordinate, kMaxLightCoordinate)},
                                               {"color", vec3(0, 1)},
                                               {"ambient", number(0, 1)}})})},
                {"description", "true: the scene's current light; or a light of its own"}};
  json o = object({{"frame", number(0, kMaxFrame)},
                   {"parameters", parameters(model, false)},
                   {"tangents", key_tangents()},
                   {"light", light},
                   {"name", string(kMaxKeyNameLength)}},
                  frame_required ? std::vector<std::string>{"frame"} : std::vector<std::string>{});
  o["examples"] = json::array({{{"frame", 12}, {"parameters", {{"jawangle", 18}}}}});
  return o;
}

json session_state(const FaceModel& model, bool with_token) {
  json expressions = {{"type", "object"},
                      {"maxProperties", sessions::kMaxSessionExpressions},
                      {"additionalProperties", object({{"parameters", parameters(model, true)}}, {"parameters"})}};
  json properties = {
      {"id", {{"type", "string"}}},
      {"model", {{"type", "string"}, {"description", "The model it animates (\"default\": the built-in head)"}}},
      {"parameters", parameters(model, true)},
      {"scene", scene(true)},
      {"animation", animation(model, true)},
      {"expressions", expressions},
      {"created_at", {{"type", "integer"}, {"description", "Unix seconds"}}},
      {"updated_at", {{"type", "integer"}, {"description", "Unix seconds"}}}};
  std::vector<std::string> required = {"id",        "model",       "parameters", "scene",
                                       "animation", "expressions", "created_at", "updated_at"};
  if (with_token) {
    properties["token"] = {{"type", "string"}, {"description", "The session's bearer token; shown only once"}};
    required.push_back("token");
  }
  return revised(object(properties, required));
}

}  // namespace mien::http::schemas
