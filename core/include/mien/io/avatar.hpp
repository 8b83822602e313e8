// Your own avatar in: a FaceModel from a binary glTF (.glb) made elsewhere (Ready Player Me,
// VRoid/VRM 1.0, Character Creator, MetaHuman exports, …). Its meshes are posed at rest and
// merged into surfaces, morph targets of one name across meshes become one target, the head,
// jaw and eye bones become the joints, and the rig is derived from the names the field uses:
// Apple ARKit's 52 blendshapes (through the same table as ARKit weights out), Oculus visemes
// (`viseme_aa`, …) and VRM 1.0 expressions, and the bones by their usual names. Every Mien
// parameter then drives the shapes and bones that mean the same (docs/interchange.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/model/face_model.hpp"

namespace mien {

struct AvatarLimits {
  size_t max_bytes = size_t(64) << 20;  // avatars run from 2 to 30 MB
  size_t max_vertices = 500000;
  size_t max_triangles = 1000000;
  size_t max_textures = 32;
  size_t max_texture_pixels = size_t(4096) * 4096;  // per texture
};

// Reads `glb` as an avatar for the parameters of `reference` (the default head: their names,
// ranges and bone drivers). Embedded textures are written to `texture_dir` (the renderer and the
// model routes read them there). A broken file gets the loader's reason; a file with no name the
// rig knows gets an error that says what was looked for and what was found.
//
// Images and buffers come only from inside the bytes (buffer views, `data:` URIs) unless
// `resource_folder` is given (a file read from disk): then also from files in that folder, and
// only there (no scheme, absolute path, `..` or symbolic link out of it), and the bytes may be a
// JSON glTF (.gltf). Any other URI is an invalid_input error whose issue points at it
// (`/images/0/uri`), worded the same whether or not what it names exists.
Result<std::shared_ptr<const FaceModel>> load_avatar(std::span<const uint8_t> glb, const FaceModel& reference,
                                                     const std::string& name, const std::filesystem::path& texture_dir,
                                                     const AvatarLimits& limits = {},
                                                     const std::filesystem::path& resource_folder = {});

}  // namespace mien
