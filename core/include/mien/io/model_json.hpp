// JSON descriptions of the model, shared by `mien info` and GET /api/v1/model.
#pragma once

#include <nlohmann/json.hpp>

#include "mien/model/expressions.hpp"
#include "mien/model/face_model.hpp"

namespace mien {

nlohmann::json describe_parameter(const Parameter& parameter);
// Parameters (name, label, group, min, max, default, unit, description), surfaces with their
// materials, vertex and triangle counts, morph targets and joints.
nlohmann::json describe_model(const FaceModel& model);
nlohmann::json describe_expressions(const FaceModel& model, const ExpressionLibrary& library);

}  // namespace mien
