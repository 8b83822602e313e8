// The built head as glTF: face.gltf and face.bin (the textures are written by FaceBuilder).
#pragma once

#include "face_builder.hpp"

namespace face_asset {

void write_gltf(const FaceBuilder& builder, const fs::path& dir);

}  // namespace face_asset
