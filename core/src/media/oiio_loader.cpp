#include <dlfcn.h>

#include <filesystem>
#include <mutex>
#include <string>

#include "media/oiio_codecs.hpp"

namespace mien {
namespace {

constexpr const char* kPluginName = "libmien_oiio.so";

// Where the plugin is: $MIEN_PLUGIN_DIR, else lib/mien beside the executable's bin/ (the
// build tree and an installed tree are laid out alike).
std::vector<std::filesystem::path> plugin_candidates() {
  std::vector<std::filesystem::path> out;
  if (const char* dir = std::getenv("MIEN_PLUGIN_DIR"); dir && *dir)
    out.push_back(std::filesystem::path(dir) / kPluginName);
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    out.push_back(exe.parent_path().parent_path() / "lib" / "mien" / kPluginName);
    out.push_back(exe.parent_path() / kPluginName);
  }
  return out;
}

}  // namespace

Result<const OiioCodecs*> oiio_codecs() {
  static std::once_flag once;
  static const OiioCodecs* codecs = nullptr;
  static std::string error;
  std::call_once(once, [] {
    std::string tried;
    for (const auto& candidate : plugin_candidates()) {
      if (!std::filesystem::exists(candidate)) {
        tried += (tried.empty() ? "" : ", ") + candidate.string();
        continue;
      }
      void* handle = ::dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!handle) {
        error = "cannot load " + candidate.string() + ": " + ::dlerror();
        return;
      }
      auto entry = reinterpret_cast<const OiioCodecs* (*)()>(::dlsym(handle, "mien_oiio_codecs"));
      if (!entry) {
        error = candidate.string() + " has no mien_oiio_codecs";
        return;
      }
      codecs = entry();  // the plugin stays loaded for the life of the process
      return;
    }
    error = "this format needs OpenImageIO support (" + std::string(kPluginName) +
            "), which is not installed (looked in " + tried + ")";
  });
  if (!codecs) return Error{error};
  return codecs;
}

}  // namespace mien
