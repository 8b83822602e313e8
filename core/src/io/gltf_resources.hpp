// Where a glTF file's images and buffers may come from. Everything a client uploads is bytes to
// parse, never a path to open: an uploaded model's resources come only from inside the file
// (buffer views, `data:` URIs). A model read from disk on the command line may also name files
// beside it, and only beside it: no scheme, no absolute path, no `..` out of its folder, no
// symbolic link that leads out of it.
#pragma once

#include <filesystem>
#include <string_view>

#include <tiny_gltf.h>

#include "mien/base/error.hpp"

namespace mien::io {

// The folder a model's relative URIs are read from; empty: none (an upload).
struct ResourceFolder {
  std::filesystem::path folder;
};

// Checks every `images[i].uri` and `buffers[i].uri` of the glTF JSON `document_text` against
// `where`. The error (invalid_input) names the first offending URI by pointer (`/images/0/uri`)
// and reads the same whether or not the file it names exists. Text that is not JSON passes:
// tinygltf reports that.
Status check_resource_uris(std::string_view document_text, const ResourceFolder& where);

// File callbacks for tinygltf that read only inside `where` (nothing at all when its folder is
// empty), for whatever the check above did not see. `where` must outlive the loader.
tinygltf::FsCallbacks confined_file_access(const ResourceFolder& where);

// The JSON chunk of a binary glTF, or the whole text of a JSON one.
std::string_view gltf_document_text(std::string_view file);

}  // namespace mien::io
