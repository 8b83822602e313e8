#include "mien/base/file_io.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>

namespace mien {

std::filesystem::path default_data_dir() {
  if (const char* env = std::getenv("MIEN_DATA_DIR"); env && *env) return env;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / "share" / "mien";
    if (std::filesystem::exists(installed / "face.gltf")) return installed;
  }
  return MIEN_SOURCE_DATA_DIR;
}

Status write_file(const std::filesystem::path& path, std::span<const uint8_t> bytes) {
  // Write beside the target, then rename: a reader never sees half a file.
  const std::filesystem::path temporary = path.string() + ".partial";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return Error{"cannot write " + path.string() + ": " + std::strerror(errno)};
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    if (!out) return Error{"cannot write " + path.string() + ": " + std::strerror(errno)};
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) return Error{"cannot write " + path.string() + ": " + ec.message()};
  return Status::success();
}

}  // namespace mien
