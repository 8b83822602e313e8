// Conversions between tinygltf's extras values and nlohmann::json, so the rig table in the
// asset's `extras` is read and written with one JSON library.
#pragma once

#include <tiny_gltf.h>
#include <nlohmann/json.hpp>

namespace mien::io {

nlohmann::json to_json(const tinygltf::Value& value);
tinygltf::Value to_gltf_value(const nlohmann::json& json);

}  // namespace mien::io
