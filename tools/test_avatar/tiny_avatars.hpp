// Tetrahedron avatars of a few hundred bytes, for the fuzzer's corpus, the VRM path and the
// refusal of a file the rig cannot use.
#pragma once

#include <filesystem>

namespace mien::test_avatar {

// With VRM names its shapes are named nothing the rig knows, and VRM 1.0's expressions and
// humanoid bones name them instead; with none, nothing names them.
enum class TinyNames { arkit, vrm, none };
void write_tiny(const std::filesystem::path& file, TinyNames names_of);

}  // namespace mien::test_avatar
