// A face session: small plain data, everything a frame needs derives from it (DESIGN.md §2).
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "mien/animation.hpp"
#include "mien/expressions.hpp"
#include "mien/parameters.hpp"
#include "mien/render.hpp"

namespace mien::sessions {

struct Session {
  std::string id;
  std::string token_sha256;  // the bearer token is never stored, only its hash
  int64_t revision = 1;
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

// Applies a (partial) scene object; problems go to `errors` with pointers under `prefix`.
struct FieldProblem {
  std::string pointer;
  std::string message;
};
Scene patch_scene(const Scene& scene, const nlohmann::json& patch, const std::string& prefix,
                  std::vector<FieldProblem>& errors);
// Adds an "unknown field" problem for every member of `object` not in `allowed`.
void reject_unknown_fields(const nlohmann::json& object, const std::string& pointer,
                           std::initializer_list<const char*> allowed, std::vector<FieldProblem>& errors);
// Applies an object of parameter values; unknown names and bad values go to `errors`.
ParameterValues patch_parameters(const FaceModel& model, const ParameterValues& values, const nlohmann::json& patch,
                                 const std::string& prefix, std::vector<FieldProblem>& errors);

}  // namespace mien::sessions
