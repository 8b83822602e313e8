// The compressed test avatars, made from a plain glb's JSON and BIN: every vertex and index view
// through meshoptimizer's encoders (EXT_meshopt_compression, with a fallback buffer), or every
// primitive through Draco's (KHR_draco_mesh_compression).
#pragma once

#include <filesystem>

namespace mien::test_avatar {

void meshopt_variant(const std::filesystem::path& plain, const std::filesystem::path& file);
void draco_variant(const std::filesystem::path& plain, const std::filesystem::path& file);

}  // namespace mien::test_avatar
