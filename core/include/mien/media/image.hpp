// 8-bit RGBA images (top row first, straight alpha) and their encoding straight into memory:
// through OpenImageIO, except GIF, which goes through GifWriter (mien/media/gif_writer.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"

namespace mien {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;  // width × height × 4

  uint8_t* pixel(int x, int y) { return &rgba[(size_t(y) * size_t(width) + size_t(x)) * 4]; }
  const uint8_t* pixel(int x, int y) const { return &rgba[(size_t(y) * size_t(width) + size_t(x)) * 4]; }
  bool has_transparency() const;
};

enum class ImageFormat { png, bmp, jpeg, webp, gif, tiff };

std::optional<ImageFormat> image_format_from_name(std::string_view name);  // "png", "jpg", ".jpeg", …
std::optional<ImageFormat> image_format_from_path(const std::filesystem::path& path);
std::string_view image_format_name(ImageFormat format);       // "png", "bmp", "jpeg", …
std::string_view image_format_extension(ImageFormat format);  // "png", "bmp", "jpg", …
std::string_view image_mime_type(ImageFormat format);
bool image_format_keeps_alpha(ImageFormat format);

// PNG is written with no row filter and zlib level 3: measured on this project's frames it
// is ~10× faster than OpenImageIO's default and no larger (docs/performance.md).
inline constexpr int kPngCompressionLevel = 3;
inline constexpr int kJpegQuality = 92;
inline constexpr int kWebpQuality = 90;

Result<std::vector<uint8_t>> encode_image(const Image& image, ImageFormat format);
// Several frames in one file (GIF, TIFF), each shown for 1/fps seconds; GIF loops forever.
Result<std::vector<uint8_t>> encode_animation(std::span<const Image> frames, ImageFormat format, double fps);
Status write_image(const Image& image, const std::filesystem::path& path);  // format from the extension

Result<Image> decode_image(std::span<const uint8_t> bytes);  // the first frame
// Every frame of an animation (GIF, TIFF), each composed over the ones before as a viewer shows it.
Result<std::vector<Image>> decode_frames(std::span<const uint8_t> bytes, size_t max_frames = 100000);
Result<Image> read_image(const std::filesystem::path& path);

// Per-channel differences, for golden-image tests: the largest and the mean absolute difference
// over all RGBA channels, in 0..255.
struct ImageDifference {
  int max = 0;
  double mean = 0.0;
};
Result<ImageDifference> compare_images(const Image& a, const Image& b);

}  // namespace mien
