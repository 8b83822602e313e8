// The image formats that need OpenImageIO (BMP, JPEG, WebP and TIFF out; everything but PNG
// in) live in a plugin, libmien_oiio.so, loaded the first time one is used: OpenImageIO links
// about 260 libraries, and binding them took 0.3 s of every `mien` command's start-up, most
// of which never touch those formats (docs/performance.md).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/media/image.hpp"

namespace mien {

struct OiioCodecs {
  // One image, or several frames (TIFF) shown for 1/fps seconds each.
  Result<std::vector<uint8_t>> (*encode)(std::span<const Image> frames, ImageFormat format, double fps);
  // Up to max_frames frames of an image in `format` (told by its magic numbers), as RGBA.
  Result<std::vector<Image>> (*decode)(std::span<const uint8_t> bytes, ImageFormat format, size_t max_frames);
};

// The plugin's codecs, loaded on first use (thread-safe); an Error when it cannot be loaded.
Result<const OiioCodecs*> oiio_codecs();

}  // namespace mien

// The plugin's one entry point.
extern "C" const mien::OiioCodecs* mien_oiio_codecs();
