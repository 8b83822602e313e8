// The rig as a table a person can read and edit (GET/PUT /api/v1/models/{id}/mapping): for each
// parameter, the morph targets it drives (by name, through piecewise-linear keys of value and
// weight) and the joints it turns (by name, about an axis, in degrees per unit).
#pragma once

#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "mien/base/json_reader.hpp"
#include "mien/model/face_model.hpp"

namespace mien {

// Bounds on a table: more than any rig needs, and a limit on what a request can ask for.
inline constexpr size_t kMaxDriversPerParameter = 64;
inline constexpr size_t kMaxKeysPerDriver = 32;
inline constexpr double kMaxDriverWeight = 10.0;
inline constexpr double kMaxDegreesPerUnit = 360.0;
inline constexpr size_t kMaxRigNameLength = 256;  // a morph target's or joint's name

// {"parameters": {name: {"morphs": [{"target", "keys": [[value, weight], …]}], "bones": [{"joint",
// "axis", "degrees_per_unit"}]}}, "morph_targets": [names], "joints": [names]}, with every
// parameter of the model (those that drive nothing have empty lists).
nlohmann::json rig_table(const FaceModel& model);

// One driver as both of the rig's JSON forms write it (this table, and the default face's glTF
// extras, docs/model.md): {"target", "keys": [[value, weight], …]} and {"joint", "axis",
// "degrees_per_unit"}.
nlohmann::json morph_driver_json(const FaceModel& model, const MorphDriver& driver);
nlohmann::json rotation_driver_json(const FaceModel& model, const RotationDriver& driver);

// A copy of `model` driven by `table` (rig_table's form; the two name lists may be left in and
// are not read): each parameter's drivers are replaced, and a parameter the table leaves out
// drives nothing. Problems (unknown names, keys out of order or range) are issues at their
// pointers, and then nothing is returned.
std::shared_ptr<const FaceModel> model_with_rig(const FaceModel& model, const JsonReader& table);

}  // namespace mien
