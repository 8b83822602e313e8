// PNG without OpenImageIO: the format every frame, texture and export of the default head
// uses, so the common paths never load OpenImageIO's 260 libraries. Encoding compresses with
// libdeflate (a third of zlib's time at a smaller size on our frames, docs/performance.md);
// decoding is libpng's, for every kind of PNG.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/media/image.hpp"

namespace mien::png {

// RGBA, 8 bits a channel, straight alpha, no filter.
Result<std::vector<uint8_t>> encode(const Image& image);
// Any PNG (grey, palette, 16-bit, interlaced, with or without alpha) as RGBA 8-bit.
Result<Image> decode(std::span<const uint8_t> bytes);

}  // namespace mien::png
