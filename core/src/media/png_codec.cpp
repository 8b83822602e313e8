#include "media/png_codec.hpp"

#include <csetjmp>
#include <cstring>
#include <memory>
#include <string>

#include <libdeflate.h>
#include <png.h>

namespace mien::png {
namespace {

// libdeflate's fastest level: on a 512×512 frame 1.7 ms and 85 kB, where zlib's level 3 through
// libpng or OpenImageIO took 3.9–4.0 ms for 92 kB (measured on this project's frames).
constexpr int kDeflateLevel = 1;
// Decoded images larger than this on either side are refused (textures are at most 4096 pixels).
constexpr uint32_t kMaxDecodedSide = 8192;

void put32(std::vector<uint8_t>& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(uint8_t(v >> shift));
}

void chunk(std::vector<uint8_t>& out, const char type[4], const uint8_t* data, size_t size) {
  put32(out, uint32_t(size));
  const size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data, data + size);
  put32(out, uint32_t(libdeflate_crc32(0, out.data() + start, size + 4)));
}

struct Compressor {
  libdeflate_compressor* c = libdeflate_alloc_compressor(kDeflateLevel);
  ~Compressor() {
    if (c) libdeflate_free_compressor(c);
  }
};

}  // namespace

Result<std::vector<uint8_t>> encode(const Image& image) {
  const size_t row = size_t(image.width) * 4;
  if (image.width <= 0 || image.height <= 0 || image.rgba.size() != row * size_t(image.height))
    return Error{"encode: the image's pixels do not match its size"};
  // Each scanline: filter type 0 (none), then its pixels.
  std::vector<uint8_t> scanlines(size_t(image.height) * (row + 1));
  for (size_t y = 0; y < size_t(image.height); ++y) {
    scanlines[y * (row + 1)] = 0;
    std::memcpy(&scanlines[y * (row + 1) + 1], &image.rgba[y * row], row);
  }
  Compressor compressor;
  if (!compressor.c) return Error{"encode: out of memory"};
  std::vector<uint8_t> deflated(libdeflate_zlib_compress_bound(compressor.c, scanlines.size()));
  const size_t size =
      libdeflate_zlib_compress(compressor.c, scanlines.data(), scanlines.size(), deflated.data(), deflated.size());
  if (size == 0) return Error{"encode: deflate failed"};

  std::vector<uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  out.reserve(out.size() + size + 64);
  std::vector<uint8_t> header;
  put32(header, uint32_t(image.width));
  put32(header, uint32_t(image.height));
  header.insert(header.end(), {8, 6, 0, 0, 0});  // 8 bits, RGBA, deflate, adaptive filtering, no interlace
  chunk(out, "IHDR", header.data(), header.size());
  chunk(out, "IDAT", deflated.data(), size);
  chunk(out, "IEND", nullptr, 0);
  return out;
}

namespace {

struct Reading {
  std::span<const uint8_t> bytes;
  size_t at = 0;
  std::string error;
};

void read_bytes(png_structp png, png_bytep out, png_size_t length) {
  auto* r = static_cast<Reading*>(png_get_io_ptr(png));
  if (length > r->bytes.size() - r->at) png_error(png, "the file ends early");
  std::memcpy(out, r->bytes.data() + r->at, length);
  r->at += length;
}

void on_error(png_structp png, png_const_charp message) {
  static_cast<Reading*>(png_get_error_ptr(png))->error = message;
  png_longjmp(png, 1);
}

void on_warning(png_structp, png_const_charp) {}

}  // namespace

Result<Image> decode(std::span<const uint8_t> bytes) {
  Reading reading{bytes, 0, {}};
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &reading, on_error, on_warning);
  if (!png) return Error{"decode: out of memory"};
  png_infop info = png_create_info_struct(png);
  // Locals that live across the setjmp are volatile or set before it.
  Image image;
  std::vector<png_bytep> rows;
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    return Error{"decode: " + (reading.error.empty() ? std::string("not a PNG") : reading.error)};
  }
  png_set_read_fn(png, &reading, read_bytes);
  png_set_user_limits(png, kMaxDecodedSide, kMaxDecodedSide);
  png_read_info(png, info);
  const png_byte color = png_get_color_type(png, info);
  const png_byte depth = png_get_bit_depth(png, info);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (depth == 16) png_set_strip_16(png);
  if (color == PNG_COLOR_TYPE_GRAY || color == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
  png_set_filler(png, 0xff, PNG_FILLER_AFTER);  // no-op where there is alpha already
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  image.width = int(png_get_image_width(png, info));
  image.height = int(png_get_image_height(png, info));
  if (png_get_rowbytes(png, info) != size_t(image.width) * 4) png_error(png, "unexpected pixel layout");
  image.rgba.resize(size_t(image.width) * size_t(image.height) * 4);
  rows.resize(size_t(image.height));
  for (size_t y = 0; y < rows.size(); ++y) rows[y] = &image.rgba[y * size_t(image.width) * 4];
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return image;
}

}  // namespace mien::png
