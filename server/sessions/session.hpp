// A face session: small plain data; everything a frame needs derives from it.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "mien/animation/animation.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/model/expressions.hpp"
#include "mien/model/parameters.hpp"
#include "mien/render/render.hpp"

namespace mien::sessions {

struct Session {
  std::string id;
  std::string token_sha256;  // the bearer token is never stored, only its hash
  int64_t revision = 1;
  std::string model;  // the face it animates (models/model_library.hpp); "" is the built-in head
  ParameterValues parameters;
  Scene scene;
  Animation animation;
  std::map<std::string, ParameterValues> expressions;  // the session's own, by name
  int64_t created_at = 0;                              // unix seconds
  int64_t updated_at = 0;
};

// The stored and served form of the state (without id and token).
nlohmann::json state_to_json(const Session& session, const FaceModel& model);
Result<Session> state_from_json(const nlohmann::json& state, const FaceModel& model);

nlohmann::json parameters_to_json(const FaceModel& model, const ParameterValues& values);
nlohmann::json scene_to_json(const Scene& scene);

// Bounds on what a session holds, besides the animation's own (mien/animation/animation.hpp).
inline constexpr size_t kMaxSessionExpressions = 100;  // the session's own expressions
inline constexpr size_t kMaxExpressionNameLength = 64;

// Applies a (partial) scene object; problems go to the reader's issues.
Scene patch_scene(const Scene& scene, const JsonReader& patch);
// Applies an object of parameter values; unknown names and bad values are issues.
ParameterValues patch_parameters(const FaceModel& model, const ParameterValues& values, const JsonReader& patch);

}  // namespace mien::sessions
