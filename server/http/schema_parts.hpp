// What the API's JSON Schemas are built from (schemas.cpp puts them together): schemas of one
// value (a bounded number, a closed object, …), and the parts of a session that several
// requests and answers share. Private to server/http.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mien/model/face_model.hpp"

namespace mien::http::schemas {

using nlohmann::json;

// ---- schemas of one value ----------------------------------------------------------------

inline json number(double min, double max) {
  return {{"type", "number"}, {"minimum", min}, {"maximum", max}};
}
inline json integer(double min, double max) {
  return {{"type", "integer"}, {"minimum", min}, {"maximum", max}};
}
inline json whole() {
  return {{"type", "integer"}, {"minimum", 0}};
}
inline json string(size_t max_length) {
  return {{"type", "string"}, {"maxLength", max_length}};
}
inline json vec3(double min, double max) {
  return {{"type", "array"}, {"items", number(min, max)}, {"minItems", 3}, {"maxItems", 3}};
}
inline json numbers() {
  return {{"type", "array"}, {"items", {{"type", "number"}}}};
}
inline json enumeration(std::initializer_list<const char*> values) {
  json list = json::array();
  for (const char* v : values) list.push_back(v);
  return {{"type", "string"}, {"enum", list}};
}
inline json nullable(json schema) {
  return {{"oneOf", json::array({std::move(schema), {{"type", "null"}}})}};
}
// An object with exactly these properties; `required` of them must be there.
inline json object(json properties, std::vector<std::string> required = {}, std::string description = "") {
  json o = {{"type", "object"}, {"properties", std::move(properties)}, {"additionalProperties", false}};
  if (!required.empty()) o["required"] = required;
  if (!description.empty()) o["description"] = description;
  return o;
}
// `schema` with a `revision` property that must be there: the answer to a session read or change.
inline json revised(json schema) {
  schema["properties"]["revision"] = {{"type", "integer"}, {"minimum", 1}, {"description", "The session's revision"}};
  schema["required"].push_back("revision");
  return schema;
}

inline json interpolation_enum() {
  return enumeration({"step", "linear", "bspline", "cardinal", "cardinal-hold", "monotone"});
}
inline constexpr const char* kModesDescription = "How the face is drawn";
inline json mode_enum() {
  return enumeration({"wireframe", "flat", "smooth", "textured"});
}

inline json framing_enum() {
  json e = enumeration({"face", "head", "bust"});
  e["description"] =
      "How close the camera stands: face (brows to chin, a close-up a turned head can leave), head, or bust (the "
      "head and neck, framed so that every head turn stays in the picture)";
  return e;
}

// ---- the parts of a session (schema_parts.cpp) ---------------------------------------------

// The parameter values of `model`; with `all_required`, every parameter (as answers give).
json parameters(const FaceModel& model, bool all_required);
json scene(bool all_required);
json light_key();
// Slopes set at a key frame, by parameter (each one the key holds).
json key_tangents();
json keyframe(const FaceModel& model);
json timed_phoneme();
// A speech clip as the animation file stores it (docs/speech.md).
json stored_speech_clip();
// The speaker's face (docs/speech.md, "A speaker's face"): brows, head, gaze and blinks from a
// clip's prosody.
json behaviour_settings(bool as_answered);
// Feeling in the text (docs/speech.md): the expressions a clip's marks chose.
json clip_expressions();
json unknown_marks();
json prosody_events();
// Idle life (docs/animation.md): blinks, gaze, head drift and breathing over the curves.
json idle_settings(bool as_answered);
// The animation file (docs/animation.md). Answers always hold every field.
json animation(const FaceModel& model, bool as_answered);
// A key frame in a request: the frame, and what the key holds (default: every current parameter).
json keyframe_input(const FaceModel& model, bool frame_required);
json session_state(const FaceModel& model, bool with_token);

// The models' schemas (schemas_models.cpp): Model, ModelSummary, ModelList, ModelCreated,
// ModelDetail, RigMapping and ModelMesh, added to `s`.
void add_model_schemas(json& s, const FaceModel& model);

}  // namespace mien::http::schemas
