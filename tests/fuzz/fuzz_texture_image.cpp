// Image decoding (textures, and frames read back): arbitrary bytes are refused or decode to an
// image whose pixel buffer matches its size.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "mien/media/image.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto image = mien::decode_image(std::span<const uint8_t>(data, size));
  if (image.ok() && image->rgba.size() != size_t(image->width) * size_t(image->height) * 4) std::abort();
  return 0;
}
