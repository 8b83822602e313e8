// The two drivers behind open_database (storage/database.hpp).
#pragma once

#include <filesystem>
#include <memory>

#include "storage/database.hpp"

namespace mien::storage {

Result<std::unique_ptr<Database>> open_sqlite(const std::filesystem::path& file);
Result<std::unique_ptr<Database>> open_postgresql(const std::string& url, int pool);

}  // namespace mien::storage
