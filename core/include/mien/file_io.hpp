// Writing outputs to disk so that nobody ever reads half of one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>

#include "mien/error.hpp"

namespace mien {

// Writes `bytes` beside `path` and renames the result over it: a reader sees the old file or
// the whole new one.
Status write_file(const std::filesystem::path& path, std::span<const uint8_t> bytes);

}  // namespace mien
