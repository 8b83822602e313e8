// Compressed glTF for the avatar reader: EXT_meshopt_compression (libmeshoptimizer) and
// KHR_draco_mesh_compression (libdraco), which tinygltf 2.7 does not decode. Their output goes
// into a GltfSource in place of the file's bytes (io/gltf_accessors.hpp).
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <vector>

#include <tiny_gltf.h>

#include "io/gltf_accessors.hpp"
#include "mien/base/error.hpp"

namespace mien::io {

// The glb with what tinygltf 2.7 refuses in compressed files patched (below); others unchanged.
Result<std::vector<uint8_t>> readable_by_tinygltf(std::span<const uint8_t> glb);
// Every EXT_meshopt_compression buffer view, decoded, into `views`.
Status decode_meshopt(const tinygltf::Model& gltf, std::map<int, std::vector<unsigned char>>& views);
// Every KHR_draco_mesh_compression primitive, decoded: its attributes and indices into `source`.
Status decode_draco(const tinygltf::Model& gltf, GltfSource& source);

}  // namespace mien::io
