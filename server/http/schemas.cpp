// The JSON Schemas (2020-12, as OpenAPI 3.1 uses them) of every request and response body.
// Bounds come from the same named constants the readers check, and parameter names and
// ranges from the model, so a client generated from the document knows both.
#include "http/api.hpp"
#include "mien/animation/animation.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/io/arkit.hpp"
#include "mien/io/gltf_export.hpp"
#include "mien/media/audio.hpp"
#include "mien/model/rig_table.hpp"
#include "mien/speech/timing_import.hpp"
#include "sessions/export_jobs.hpp"
#include "sessions/session.hpp"

namespace mien::http {
namespace {

using nlohmann::json;

json number(double min, double max) {
  return {{"type", "number"}, {"minimum", min}, {"maximum", max}};
}
json integer(double min, double max) {
  return {{"type", "integer"}, {"minimum", min}, {"maximum", max}};
}
json whole() {
  return {{"type", "integer"}, {"minimum", 0}};
}
json string(size_t max_length) {
  return {{"type", "string"}, {"maxLength", max_length}};
}
json vec3(double min, double max) {
  return {{"type", "array"}, {"items", number(min, max)}, {"minItems", 3}, {"maxItems", 3}};
}
json numbers() {
  return {{"type", "array"}, {"items", {{"type", "number"}}}};
}
json enumeration(std::initializer_list<const char*> values) {
  json list = json::array();
  for (const char* v : values) list.push_back(v);
  return {{"type", "string"}, {"enum", list}};
}
json nullable(json schema) {
  return {{"oneOf", json::array({std::move(schema), {{"type", "null"}}})}};
}
// An object with exactly these properties; `required` of them must be there.
json object(json properties, std::vector<std::string> required = {}, std::string description = "") {
  json o = {{"type", "object"}, {"properties", std::move(properties)}, {"additionalProperties", false}};
  if (!required.empty()) o["required"] = required;
  if (!description.empty()) o["description"] = description;
  return o;
}
// `schema` with a `revision` property that must be there: the answer to a session read or change.
json revised(json schema) {
  schema["properties"]["revision"] = {{"type", "integer"}, {"minimum", 1}, {"description", "The session's revision"}};
  schema["required"].push_back("revision");
  return schema;
}

json interpolation_enum() {
  return enumeration({"step", "linear", "bspline", "cardinal", "cardinal-hold", "monotone"});
}
const char* const kModesDescription = "How the face is drawn";
json mode_enum() {
  return enumeration({"wireframe", "flat", "smooth", "textured"});
}

json framing_enum() {
  json e = enumeration({"face", "head", "bust"});
  e["description"] =
      "How close the camera stands: face (brows to chin, a close-up a turned head can leave), head, or bust (the "
      "head and neck, framed so that every head turn stays in the picture)";
  return e;
}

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
json behaviour_settings(bool as_answered);
json clip_expressions();
json unknown_marks();
json prosody_events();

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

// The animation file (docs/animation.md). Answers always hold every field.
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

json model_schema() {
  json parameter = object({{"name", {{"type", "string"}}},
                           {"label", {{"type", "string"}}},
                           {"group", {{"type", "string"}}},
                           {"min", {{"type", "number"}}},
                           {"max", {{"type", "number"}}},
                           {"default", {{"type", "number"}}},
                           {"unit", {{"type", "string"}}},
                           {"description", {{"type", "string"}}}},
                          {"name", "label", "group", "min", "max", "default", "unit", "description"});
  json surface = object({{"name", {{"type", "string"}}},
                         {"vertices", whole()},
                         {"triangles", whole()},
                         {"material", object({{"color", vec3(0, 1)},
                                              {"texture", nullable({{"type", "string"}})},
                                              {"skin_tinted", {{"type", "boolean"}}},
                                              {"double_sided", {{"type", "boolean"}}}},
                                             {"color", "texture", "skin_tinted", "double_sided"})}},
                        {"name", "vertices", "triangles", "material"});
  json target = object({{"name", {{"type", "string"}}}, {"vertices", whole()}}, {"name", "vertices"});
  json joint =
      object({{"name", {{"type", "string"}}}, {"parent", nullable({{"type", "string"}})}, {"pivot", vec3(-1e6, 1e6)}},
             {"name", "parent", "pivot"});
  json reach = {{"type", "array"},
                {"items", vec3(-1e6, 1e6)},
                {"description",
                 "The outermost points the framing's vertices can reach, along a few hundred directions: the "
                 "camera looks at their bounding box's centre and stands back until they fit, times `margin`, "
                 "then zoom divides the gap to their nearest point (a client fitting them so draws the "
                 "server's picture)"}};
  json box = object({{"min", vec3(-1e6, 1e6)}, {"max", vec3(-1e6, 1e6)}, {"reach", reach}, {"margin", number(1, 2)}},
                    {"min", "max", "reach", "margin"});
  return object(
      {{"name", {{"type", "string"}}},
       {"vertices", whole()},
       {"triangles", whole()},
       {"parameters", {{"type", "array"}, {"items", parameter}}},
       {"surfaces", {{"type", "array"}, {"items", surface}}},
       {"morph_targets", {{"type", "array"}, {"items", target}}},
       {"joints", {{"type", "array"}, {"items", joint}}},
       {"bounds", object({{"min", vec3(-1e6, 1e6)}, {"max", vec3(-1e6, 1e6)}}, {"min", "max"})},
       {"framing", object({{"min", vec3(-1e6, 1e6)}, {"max", vec3(-1e6, 1e6)}}, {"min", "max"},
                          "The rest bounds of what the bust framing shows: the head and neck, not a full-body "
                          "avatar's body")},
       {"rest_pose",
        {{"type", "array"},
         {"items", object({{"bone", {{"type", "string"}}},
                           {"axis", vec3(-1, 1)},
                           {"degrees", number(-180, 180)},
                           {"from_vertical", number(0, 180)},
                           {"to_vertical", number(0, 180)}},
                          {"bone", "axis", "degrees", "from_vertical", "to_vertical"})},
         {"description",
          "What the reader changed of the file's rest pose: each upper arm the file left raised (a T- or A-pose, "
          "from_vertical degrees from hanging down) turned about its shoulder by `degrees` to hang to_vertical "
          "from down. Empty when nothing changed. A glb export with rest_pose: file gives the file's own rest"}}},
       {"framings", object({{"face", box}, {"head", box}, {"bust", box}}, {"face", "head", "bust"},
                           "The rest bounds of what each framing shows (scene.camera.framing): face, brows to chin; "
                           "head; bust, the head and neck")}},
      {"name", "vertices", "triangles", "parameters", "surfaces", "morph_targets", "joints", "bounds", "framing",
       "framings", "rest_pose"});
}

// An uploaded model or the built-in head, as GET /models lists it.
json model_summary_properties() {
  return {{"id", {{"type", "string"}, {"description", "\"default\" for the built-in head"}}},
          {"name", {{"type", "string"}}},
          {"builtin", {{"type", "boolean"}}},
          {"created_at", {{"type", "integer"}, {"description", "Unix seconds (0 for the built-in head)"}}},
          {"file_bytes", {{"type", "integer"}, {"minimum", 0}, {"description", "The .glb as uploaded"}}},
          {"vertices", whole()},
          {"triangles", whole()},
          {"morph_targets", whole()},
          {"joints", whole()},
          {"driven_parameters",
           {{"type", "array"}, {"items", {{"type", "string"}}}, {"description", "Parameters that move something"}}},
          {"mapping_edited", {{"type", "boolean"}, {"description", "Its rig was set by PUT …/mapping"}}},
          {"sessions", {{"type", "integer"}, {"minimum", 0}, {"description", "Sessions that animate it"}}}};
}
const std::vector<std::string> kModelSummaryRequired = {
    "id",        "name",          "builtin", "created_at",        "file_bytes",     "vertices",
    "triangles", "morph_targets", "joints",  "driven_parameters", "mapping_edited", "sessions"};

json rig_mapping(const FaceModel& model) {
  const json keys = {
      {"type", "array"},
      {"minItems", 1},
      {"maxItems", kMaxKeysPerDriver},
      {"items",
       {{"type", "array"},
        {"prefixItems", json::array({{{"type", "number"}}, number(-kMaxDriverWeight, kMaxDriverWeight)})},
        {"minItems", 2},
        {"maxItems", 2}}},
      {"description", "[parameter value, weight] pairs, values increasing"}};
  const json morph = object({{"target", string(kMaxRigNameLength)}, {"keys", keys}}, {"target", "keys"});
  const json bone = object({{"joint", string(kMaxRigNameLength)},
                            {"axis", vec3(-1e6, 1e6)},
                            {"degrees_per_unit", number(-kMaxDegreesPerUnit, kMaxDegreesPerUnit)}},
                           {"joint", "axis", "degrees_per_unit"});
  json drivers = object({{"morphs", {{"type", "array"}, {"items", morph}, {"maxItems", kMaxDriversPerParameter}}},
                         {"bones", {{"type", "array"}, {"items", bone}, {"maxItems", kMaxDriversPerParameter}}}});
  json names = json::array();
  for (const Parameter& p : model.parameters) names.push_back(p.name);
  for (const VisemeShape& v : kVisemeShapes) names.push_back(v.shape);  // an avatar's own (mien/animation/lipsync.hpp)
  json parameters = {{"type", "object"},
                     {"propertyNames", {{"enum", names}}},
                     {"additionalProperties", drivers},
                     {"description", "Each parameter's drivers; one left out drives nothing"}};
  const json list = {{"type", "array"}, {"items", {{"type", "string"}}}};
  return object({{"parameters", parameters}, {"morph_targets", list}, {"joints", list}}, {"parameters"},
                "The rig: what each parameter drives (morph_targets and joints list what the model has; PUT ignores "
                "them)");
}

json model_mesh() {
  json surface =
      object({{"name", {{"type", "string"}}},
              {"first_vertex", whole()},
              {"vertex_count", whole()},
              {"first_index", whole()},
              {"index_count", whole()},
              {"material",
               object({{"color", vec3(0, 1)},
                       {"skin_tinted", {{"type", "boolean"}}},
                       {"specular", {{"type", "number"}}},
                       {"wrap", vec3(0, 1)},
                       {"gloss", {{"type", "number"}, {"minimum", 0.1}, {"maximum", 16}}},
                       {"anisotropy", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}}},
                       {"double_sided", {{"type", "boolean"}}},
                       {"texture", nullable({{"type", "string"}})}},
                      {"color", "skin_tinted", "specular", "wrap", "gloss", "anisotropy", "double_sided", "texture"})}},
             {"name", "first_vertex", "vertex_count", "first_index", "index_count", "material"});
  return object({{"vertices", whole()},
                 {"positions", numbers()},
                 {"normals", numbers()},
                 {"uvs", numbers()},
                 {"colors", nullable(numbers())},
                 {"indices", {{"type", "array"}, {"items", whole()}}},
                 {"surfaces", {{"type", "array"}, {"items", surface}}},
                 {"skin_color", vec3(0, 1)}},
                {"vertices", "positions", "normals", "uvs", "colors", "indices", "surfaces", "skin_color"});
}

}  // namespace

json api_schemas(const FaceModel& model) {
  json s = json::object();
  s["Problem"] = object(
      {{"type", {{"type", "string"}}},
       {"title", {{"type", "string"}}},
       {"status", integer(400, 599)},
       {"detail", {{"type", "string"}}},
       {"errors",
        {{"type", "array"},
         {"description", "One entry per bad field: an RFC 6901 pointer into the body (or /name for a query parameter)"},
         {"items",
          object({{"pointer", {{"type", "string"}}}, {"message", {{"type", "string"}}}}, {"pointer", "message"})}}}},
      {"type", "title", "status", "detail"}, "RFC 9457 problem details");
  s["Health"] =
      object({{"status", {{"const", "ok"}}},
              {"sessions", whole()},
              {"replica",
               {{"type", "string"},
                {"description", "This server's name among the replicas that share its database (--replica)"}}},
              {"version", {{"type", "string"}}}},
             {"status", "sessions", "replica", "version"});
  s["Model"] = model_schema();
  s["ModelSummary"] = object(model_summary_properties(), kModelSummaryRequired);
  s["ModelList"] = object({{"models", {{"type", "array"}, {"items", schema_ref("ModelSummary")}}}}, {"models"});
  {
    json created = model_summary_properties();
    created["token"] = {{"type", "string"}, {"description", "The model's bearer token; shown only once"}};
    std::vector<std::string> required = kModelSummaryRequired;
    required.push_back("token");
    s["ModelCreated"] = object(created, required);
    json detail = model_schema();
    const json summary = model_summary_properties();
    for (const auto& [key, value] : summary.items())
      if (!detail["properties"].contains(key)) detail["properties"][key] = value;
    for (const char* key :
         {"id", "builtin", "created_at", "file_bytes", "driven_parameters", "mapping_edited", "sessions"})
      detail["required"].push_back(key);
    s["ModelDetail"] = detail;
  }
  s["RigMapping"] = rig_mapping(model);
  s["ModelMesh"] = model_mesh();
  s["ExpressionPresets"] = object({{"expressions",
                                    {{"type", "array"},
                                     {"items", object({{"name", {{"type", "string"}}},
                                                       {"description", {{"type", "string"}}},
                                                       {"parameters", parameters(model, true)}},
                                                      {"name", "description", "parameters"})}}}},
                                  {"expressions"});
  s["Visemes"] = object({{"visemes", s["ExpressionPresets"]["properties"]["expressions"]}}, {"visemes"});
  s["Voices"] = object({{"voices",
                         {{"type", "array"},
                          {"items", object({{"name", {{"type", "string"}}},
                                            {"language", {{"type", "string"}}},
                                            {"identifier", {{"type", "string"}}},
                                            {"gender", enumeration({"male", "female", "unknown"})}},
                                           {"name", "language", "identifier", "gender"})}}}},
                       {"voices"});
  json speech_request =
      object({{"text", {{"type", "string"}, {"minLength", 1}, {"maxLength", kMaxSpeechTextBytes}}},
              {"voice",
               {{"type", "string"},
                {"maxLength", kMaxVoiceNameLength},
                {"description", "A language (en-us), voice name or identifier; default en-us"}}},
              {"rate", number(kMinSpeechRate, kMaxSpeechRate)},
              {"pitch", number(kMinSpeechPitch, kMaxSpeechPitch)},
              {"ssml", {{"type", "boolean"}, {"description", "The text is SSML (espeak-ng's own support)"}}},
              {"marks",
               {{"type", "boolean"},
                {"description",
                 "Read [happy], [sad 0.5], emoji and <mien:expression name intensity> as expressions "
                 "and leave them unspoken (default true); false speaks the text as written"}}},
              {"start", number(0, kMaxFrame)},
              {"behaviour", behaviour_settings(false)}},
             {"text"},
             "rate in words per minute; start: the frame the speech begins at; behaviour: the speaker's "
             "face (on by default)");
  speech_request["examples"] = json::array({{{"text", "Hello, how are you?"}, {"voice", "en-us"}}});
  s["SpeechRequest"] = speech_request;
  s["SpeechForm"] = object(
      {{"audio",
        {{"type", "string"},
         {"contentMediaType", "audio/*"},
         {"description", "The recording: WAV, FLAC, Ogg (Vorbis, Opus), MP3 or any format libsndfile reads; at most " +
                             std::to_string(kMaxRecordingBytes >> 20) + " MiB and " +
                             format_number(kMaxRecordingSeconds) + " s, " + std::to_string(kMinAudioChannels) + "–" +
                             std::to_string(kMaxAudioChannels) + " channels (mixed down), " +
                             std::to_string(kMinAudioSampleRate) + "–" + std::to_string(kMaxAudioSampleRate) + " Hz"}}},
       {"transcript",
        {{"type", "string"},
         {"maxLength", kMaxSpeechTextBytes},
         {"description", "What the recording says, in the voice's language: the phones are aligned to it"}}},
       {"voice",
        {{"type", "string"},
         {"maxLength", kMaxVoiceNameLength},
         {"description", "The transcript's (or a word timing file's) espeak-ng voice; default en-us"}}},
       {"start", {{"type", "string"}, {"description", "The frame the clip begins at (default: after the last clip)"}}},
       {"cues",
        {{"type", "string"},
         {"maxLength", kMaxTimingFileBytes},
         {"description",
          "A timing file instead of recognition: Rhubarb TSV or JSON, Azure visemes, Oculus visemes, "
          "ARPAbet or IPA phonemes, words or ElevenLabs characters (docs/speech.md)"}}}},
      {}, "audio, or cues (with audio optionally): the job recognises, aligns or imports, then adds the clip");
  s["StatelessSpeechRequest"] = speech_request;
  s["StatelessSpeechRequest"]["properties"]["fps"] = number(kMinFps, kMaxFps);
  json answered_phoneme = timed_phoneme();
  answered_phoneme["properties"]["visemes"] = {{"type", "array"}, {"items", {{"type", "string"}}}};
  answered_phoneme["required"].push_back("visemes");
  json clip = stored_speech_clip();
  clip["properties"]["phonemes"] = {{"type", "array"}, {"items", answered_phoneme}};
  clip["properties"]["end"] = number(0, kMaxFrame);
  clip["properties"]["visemes"] = {{"type", "array"},
                                   {"items", object({{"viseme", {{"type", "string"}}},
                                                     {"phoneme", {{"type", "string"}}},
                                                     {"start", {{"type", "number"}}},
                                                     {"end", {{"type", "number"}}},
                                                     {"frame", {{"type", "number"}}}},
                                                    {"viseme", "phoneme", "start", "end", "frame"})}};
  clip["properties"]["unknown_symbols"] = {{"type", "array"}, {"items", {{"type", "string"}}}};
  clip["properties"]["behaviour"] = behaviour_settings(true);
  for (const char* r :
       {"end", "visemes", "unknown_symbols", "rate", "pitch", "ssml", "prosody", "behaviour", "marks", "expressions"})
    clip["required"].push_back(r);
  json created_clip = clip;  // as POST …/speech answers: with the marks that chose nothing
  created_clip["properties"]["unknown_marks"] = unknown_marks();
  created_clip["required"].push_back("unknown_marks");
  s["SpeechClip"] = revised(clip);
  s["SpeechClip"]["properties"]["location"] = {{"type", "string"}, {"description", "A speech job's: the clip's URL"}};
  s["SpeechClips"] = revised(object({{"clips", {{"type", "array"}, {"items", clip}}}}, {"clips"}));
  s["SpeechClipIds"] = revised(object({{"clips", {{"type", "array"}, {"items", {{"type", "string"}}}}}}, {"clips"}));
  s["SpeechClipCreated"] = revised(created_clip);
  json result = created_clip;
  result["properties"]["fps"] = number(kMinFps, kMaxFps);
  result["properties"]["keyframes"] = {{"type", "array"}, {"items", keyframe(model)}};
  result["properties"]["animation"] = animation(model, true);
  result["properties"]["behaviour_keyframes"] = {
      {"type", "array"},
      {"items", object({{"frame", number(0, kMaxFrame)},
                        {"parameters", {{"type", "object"}, {"additionalProperties", {{"type", "number"}}}}}},
                       {"frame", "parameters"})},
      {"description",
       "What the speaker's face adds at each frame of the clip and a second after it: offsets of the parameters it "
       "moves (the eyelid's negative as it closes); empty when the behaviour is off"}};
  for (const char* r : {"fps", "keyframes", "animation", "behaviour_keyframes"}) result["required"].push_back(r);
  s["SpeechResult"] = result;
  s["Parameters"] = parameters(model, false);
  s["ScenePatch"] = scene(false);
  s["Animation"] = animation(model, false);
  s["AnimationRevised"] = revised(animation(model, true));
  s["AnimationRevised"]["properties"]["fit"] = object(
      {{"frames", whole()},
       {"fps", number(kMinFps, kMaxFps)},
       {"rms", {{"type", "number"}, {"minimum", 0}}},
       {"worst", {{"type", "number"}, {"minimum", 0}}},
       {"worst_shape", {{"type", "string"}}},
       {"worst_time", {{"type", "number"}, {"minimum", 0}}},
       {"ignored_columns", {{"type", "array"}, {"items", {{"type", "string"}}}}}},
      {"frames", "fps", "rms", "worst"},
      "A Live Link Face take's fit: key frames made, its frame rate, the RMS and the worst difference of the ARKit "
      "weights the key frames give from the take's (0..1), where the worst was, and columns that were not read");
  s["AnimationPatch"] = object({{"fps", number(kMinFps, kMaxFps)},
                                {"interpolation", interpolation_enum()},
                                {"tension", number(0, 1)},
                                {"tracks", animation(model, false)["properties"]["tracks"]},
                                {"idle", idle_settings(false)},
                                {"behaviour", behaviour_settings(false)}});
  s["SpeechClipPatch"] = object({{"behaviour", behaviour_settings(false)}}, {"behaviour"},
                                "Merged member by member: {\"enabled\": false} keeps the amount and the seed");
  s["SessionCreate"] = object(
      {{"model", {{"type", "string"}, {"description", "A model's id (GET /models); default: the built-in head"}}},
       {"parameters", schema_ref("Parameters")},
       {"scene", schema_ref("ScenePatch")},
       {"animation", schema_ref("Animation")}},
      {}, "Where the session starts; each part defaults (built-in head, neutral face, default scene, no keys)");
  s["SessionState"] = session_state(model, false);
  s["SessionCreated"] = session_state(model, true);
  s["ParametersChanged"] = revised(object({{"parameters", parameters(model, true)}}, {"parameters"}));
  s["ParametersAt"] = revised(
      object({{"parameters", parameters(model, true)},
              {"frame", number(0, kMaxFrame)},
              {"light", object({{"position", vec3(-kMaxLightCoordinate, kMaxLightCoordinate)}, {"color", vec3(0, 1)}},
                               {"position", "color"})}},
             {"parameters"}));
  json blend = {{"type", "object"},
                {"minProperties", 1},
                {"additionalProperties", number(0, 1)},
                {"description", "Expression weights (presets or the session's own)"}};
  s["ExpressionChoice"] = {
      {"oneOf", json::array({object({{"name", string(sessions::kMaxExpressionNameLength)}}, {"name"}),
                             object({{"blend", blend}}, {"blend"})})},
      {"examples", json::array({{{"name", "happy"}}, {{"blend", {{"happy", 0.7}, {"surprise", 0.3}}}}})}};
  s["SceneRevised"] = revised(object({{"scene", scene(true)}}, {"scene"}));
  s["KeyFrameInput"] = keyframe_input(model, true);
  s["KeyFrameChange"] = keyframe_input(model, false);
  s["KeyFrames"] = revised(object(
      {{"keyframes", {{"type", "array"}, {"items", keyframe(model)}, {"maxItems", kMaxKeyFrames}}}}, {"keyframes"}));
  const json pair = {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2}};
  const json sampled_light =
      object({{"position", {{"type", "array"}, {"items", vec3(-kMaxLightCoordinate, kMaxLightCoordinate)}}},
              {"color", {{"type", "array"}, {"items", vec3(0, 1)}}}},
             {"position", "color"});
  s["Curves"] = revised(object(
      {{"frames", numbers()},
       {"curves", {{"type", "object"}, {"additionalProperties", numbers()}}},
       {"keys", {{"type", "object"}, {"additionalProperties", {{"type", "array"}, {"items", pair}}}}},
       {"tangents", {{"type", "object"}, {"additionalProperties", numbers()}}},
       {"light", sampled_light}},
      {"frames", "curves", "keys", "tangents"},
      "Per parameter, its value at each sampled frame, its keys as [frame, value], and the slope (value per frame) "
      "its key track leaves each key at (empty for linear, step and bspline, which have no tangents)"));
  s["SessionMesh"] =
      object({{"vertices", whole()}, {"revision", integer(1, 9e15)}, {"positions", numbers()}, {"normals", numbers()}},
             {"vertices", "revision", "positions", "normals"});
  s["SessionExpressionInput"] =
      object({{"parameters", schema_ref("Parameters")}}, {},
             "The expression's parameters (unnamed ones neutral); without them, the current ones");
  s["SessionExpression"] =
      revised(object({{"name", string(sessions::kMaxExpressionNameLength)}, {"parameters", parameters(model, true)}},
                     {"name", "parameters"}));
  s["SessionExpressionNames"] =
      revised(object({{"expressions", {{"type", "array"}, {"items", {{"type", "string"}}}}}}, {"expressions"}));
  s["ExportRequest"] =
      object({{"format", enumeration({"webm", "gif", "png-frames", "glb"})},
              {"width", integer(kMinImageSize, kMaxImageSize)},
              {"height", integer(kMinImageSize, kMaxImageSize)},
              {"mode", mode_enum()},
              {"framing", framing_enum()},
              {"from", number(0, kMaxFrame)},
              {"to", number(0, kMaxFrame)},
              {"fps", number(kMinFps, kMaxFps)},
              {"crf", integer(kMinCrf, kMaxCrf)},
              {"bitrate", integer(kMinVideoBitrate, kMaxVideoBitrate)},
              {"speed", integer(kMinVideoSpeed, kMaxVideoSpeed)},
              {"rest_pose", enumeration({"relaxed", "file"})}},
             {},
             "At most " + std::to_string(sessions::kMaxJobFrames) +
                 " frames; fps (default the animation's) steps through its frames; crf (default " +
                 std::to_string(kDefaultCrf) + "), bitrate (kbit/s, instead of crf) and speed (VP9 realtime, default " +
                 std::to_string(kDefaultVideoSpeed) +
                 ") are for webm. mode and framing (default the session's scene's) say how it is drawn. A glb is not "
                 "rendered: width, height, mode, framing and fps are "
                 "refused, and its range may hold " +
                 std::to_string(kMaxGlbSamples) +
                 " frames; its rest_pose is relaxed (the pose shown: an avatar's raised arms lowered, the model's "
                 "rest_pose) or file (the file's own rest)");
  s["ExportRequest"]["examples"] = json::array({{{"format", "webm"}, {"width", 512}, {"height", 512}},
                                                {{"format", "gif"}, {"width", 256}, {"height", 256}},
                                                {{"format", "glb"}}});
  s["Job"] = object(
      {{"id", {{"type", "string"}}},
       {"kind", enumeration({"export", "speech"})},
       {"session", {{"type", "string"}}},
       {"state", enumeration({"queued", "running", "done", "failed"})},
       {"frames_done", whole()},
       {"frames_total", whole()},
       {"progress", number(0, 1)},
       {"error", {{"type", "string"}}},
       {"problems",
        {{"type", "array"},
         {"items",
          object({{"pointer", {{"type", "string"}}}, {"message", {{"type", "string"}}}}, {"pointer", "message"})},
         {"description", "A failed job's problems, each naming the field (as a 422's)"}}},
       {"result",
        {{"type", "string"}, {"description", "Where the result is, once done: the file, or a speech job's clip"}}},
       {"bytes", whole()}},
      {"id", "kind", "session", "state", "progress"}, "An export has frames_done and frames_total");
  {
    json names = json::array(), pose = json::array();
    for (std::string_view n : kArkitShapes) names.push_back(n);
    for (std::string_view n : kLiveLinkPoseColumns) pose.push_back(n);
    const json unit_weights = {
        {"type", "array"}, {"items", number(0, 1)}, {"minItems", kArkitShapeCount}, {"maxItems", kArkitShapeCount}};
    const json angles = {{"type", "array"},
                         {"items", {{"type", "number"}}},
                         {"minItems", kLiveLinkPoseCount},
                         {"maxItems", kLiveLinkPoseCount}};
    s["ArkitFrames"] = object(
        {{"fps", number(kMinFps, kMaxFps)},
         {"names", {{"type", "array"}, {"items", {{"type", "string"}}}, {"const", names}}},
         {"pose_names", {{"type", "array"}, {"items", {{"type", "string"}}}, {"const", pose}}},
         {"frames",
          {{"type", "array"},
           {"items", object({{"frame", number(0, kMaxFrame)},
                             {"time", {{"type", "number"}, {"minimum", 0}}},
                             {"weights", unit_weights},
                             {"pose", angles}},
                            {"frame", "time", "weights", "pose"})}}}},
        {"fps", "names", "pose_names", "frames"},
        "ARKit's 52 blendshape weights per frame (in `names` order) and the head and eye angles in radians (in "
        "`pose_names` order), from the parameters through the ARKit mapping (docs/interchange.md); time 0 is `from`");
  }
  s["RenderRequest"] =
      object({{"model", {{"type", "string"}, {"description", "A model's id (default: the built-in head)"}}},
              {"parameters", schema_ref("Parameters")},
              {"expression", string(sessions::kMaxExpressionNameLength)},
              {"blend", blend},
              {"animation", schema_ref("Animation")},
              {"frame", number(0, kMaxFrame)},
              {"scene", schema_ref("ScenePatch")},
              {"width", integer(kMinImageSize, kMaxImageSize)},
              {"height", integer(kMinImageSize, kMaxImageSize)},
              {"format", enumeration({"png", "bmp", "jpg", "jpeg", "webp"})}},
             {}, "Everything a frame needs; parameters apply over the expression or blend");
  s["RenderRequest"]["examples"] = json::array({{{"expression", "happy"}, {"width", 256}, {"height", 256}}});
  return s;
}

}  // namespace mien::http
