// Files: writing outputs so that nobody ever reads half of one, and where Mien's data is.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>

#include "mien/base/error.hpp"

namespace mien {

// Writes `bytes` beside `path` and renames the result over it: a reader sees the old file or
// the whole new one.
Status write_file(const std::filesystem::path& path, std::span<const uint8_t> bytes);

// Where the default asset lives: $MIEN_DATA_DIR, else `share/mien` beside the executable's
// directory, else the source tree's core/data.
std::filesystem::path default_data_dir();

}  // namespace mien
