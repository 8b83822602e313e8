#include "io/gltf_resources.hpp"

#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <optional>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>

#include "mien/base/json_reader.hpp"

namespace mien::io {
namespace {

using nlohmann::json;

constexpr uintmax_t kMaxResourceBytes = uintmax_t(256) << 20;  // a file beside a model, read whole

// RFC 3986 percent-decoding; nullopt for a broken escape or an escaped NUL.
std::optional<std::string> percent_decoded(std::string_view text) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    if (text.size() - i < 3) return std::nullopt;
    const int high = hex(text[i + 1]), low = hex(text[i + 2]);
    if (high < 0 || low < 0 || (high == 0 && low == 0)) return std::nullopt;
    out += char(high * 16 + low);
    i += 2;
  }
  return out;
}

bool has_scheme(std::string_view uri) {
  // scheme = ALPHA *( ALPHA / DIGIT / "+" / "-" / "." ) ":"
  if (uri.empty() || !std::isalpha(static_cast<unsigned char>(uri[0]))) return false;
  for (char c : uri) {
    if (c == ':') return true;
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '-' && c != '.') return false;
  }
  return false;
}

// `path` with its symbolic links resolved lies inside `folder` (itself resolved).
bool inside(const std::filesystem::path& folder, const std::filesystem::path& path) {
  std::error_code ec;
  const auto root = std::filesystem::canonical(folder, ec);
  if (ec) return false;
  const auto target = std::filesystem::weakly_canonical(path, ec);
  if (ec) return false;
  const auto relative = target.lexically_relative(root);
  return !relative.empty() && *relative.begin() != ".." && !relative.is_absolute();
}

// Why a relative URI may not be read from `folder`, or nullopt when it may.
std::optional<std::string> refusal(const std::string& uri, const ResourceFolder& where, const char* what) {
  if (uri.rfind("data:", 0) == 0) return std::nullopt;  // inside the file
  if (where.folder.empty())
    return std::string("an uploaded model's ") + what + " must be inside the file (" +
           (std::string(what) == "images" ? "a buffer view" : "the .glb's binary chunk") +
           " or a data: URI); a URI naming anything else is not read";
  const auto decoded = percent_decoded(uri);
  if (!decoded || decoded->empty()) return std::string("is not a usable URI");
  if (has_scheme(*decoded)) return std::string("names a URI scheme; only files beside the model are read");
  if (decoded->front() == '/' || decoded->front() == '\\' || decoded->find('\\') != std::string::npos)
    return std::string("is an absolute path; only files beside the model are read");
  for (const auto& part : std::filesystem::path(*decoded))
    if (part == "..") return std::string("steps out of the model's folder ('..'); only files beside it are read");
  const auto path = where.folder / *decoded;
  if (!inside(where.folder, path)) return std::string("leads out of the model's folder (a symbolic link)");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return std::string("names no file beside the model");
  return std::nullopt;
}

bool refuse_exists(const std::string&, void*) {
  return false;
}
std::string same_path(const std::string& path, void*) {
  return path;  // never tinygltf's default, which expands ~ and environment variables
}
bool refuse_read(std::vector<unsigned char>*, std::string* error, const std::string&, void*) {
  if (error) *error = "not read";
  return false;
}
bool refuse_write(std::string* error, const std::string&, const std::vector<unsigned char>&, void*) {
  if (error) *error = "not written";
  return false;
}

bool confined_exists(const std::string& path, void* where) {
  const auto& folder = static_cast<const ResourceFolder*>(where)->folder;
  std::error_code ec;
  return !folder.empty() && inside(folder, path) && std::filesystem::is_regular_file(path, ec);
}

bool confined_read(std::vector<unsigned char>* out, std::string* error, const std::string& path, void* where) {
  if (!confined_exists(path, where)) return refuse_read(out, error, path, where);
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size > kMaxResourceBytes) {
    if (error) *error = "too large to read";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  out->resize(size_t(size));
  if (!in.read(reinterpret_cast<char*>(out->data()), std::streamsize(size))) {
    if (error) *error = "cannot be read";
    return false;
  }
  return true;
}

}  // namespace

Status check_resource_uris(std::string_view document_text, const ResourceFolder& where) {
  const json document = json::parse(document_text, nullptr, false);
  if (document.is_discarded() || !document.is_object()) return {};
  InputIssues issues;
  for (const auto& [key, what] : {std::pair{"images", "images"}, std::pair{"buffers", "buffers"}}) {
    const auto list = document.find(key);
    if (list == document.end() || !list->is_array()) continue;
    for (size_t i = 0; i < list->size(); ++i) {
      const json& item = (*list)[i];
      if (!item.is_object() || !item.contains("uri")) continue;
      const std::string pointer = std::string("/") + key + "/" + std::to_string(i) + "/uri";
      if (!item["uri"].is_string()) {
        issues.push_back({pointer, "must be a string"});
        continue;
      }
      if (auto why = refusal(item["uri"].get<std::string>(), where, what)) issues.push_back({pointer, *why});
    }
  }
  if (issues.empty()) return {};
  return issues_error(issues);
}

tinygltf::FsCallbacks confined_file_access(const ResourceFolder& where) {
  tinygltf::FsCallbacks callbacks{};
  callbacks.ExpandFilePath = same_path;
  callbacks.WriteWholeFile = refuse_write;
  callbacks.user_data = const_cast<ResourceFolder*>(&where);
  if (where.folder.empty()) {
    callbacks.FileExists = refuse_exists;
    callbacks.ReadWholeFile = refuse_read;
  } else {
    callbacks.FileExists = confined_exists;
    callbacks.ReadWholeFile = confined_read;
  }
  return callbacks;
}

std::string_view gltf_document_text(std::string_view file) {
  if (file.size() >= 20 && file.substr(0, 4) == "glTF") {
    uint32_t length = 0, type = 0;
    std::memcpy(&length, file.data() + 12, 4);
    std::memcpy(&type, file.data() + 16, 4);
    if (type == 0x4E4F534A && size_t(length) <= file.size() - 20) return file.substr(20, length);
    return {};
  }
  return file;
}

}  // namespace mien::io
