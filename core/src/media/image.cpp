#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "mien/base/file_io.hpp"
#include "mien/base/text.hpp"
#include "mien/media/gif_writer.hpp"
#include "mien/media/image.hpp"

#include "media/oiio_codecs.hpp"
#include "media/png_codec.hpp"

namespace mien {
namespace {

// The format of encoded bytes, from their magic numbers.
std::optional<ImageFormat> sniff(std::span<const uint8_t> b) {
  auto starts = [&](std::initializer_list<uint8_t> magic) {
    return b.size() >= magic.size() && std::equal(magic.begin(), magic.end(), b.begin());
  };
  if (starts({0x89, 'P', 'N', 'G'})) return ImageFormat::png;
  if (starts({'B', 'M'})) return ImageFormat::bmp;
  if (starts({0xFF, 0xD8, 0xFF})) return ImageFormat::jpeg;
  if (starts({'G', 'I', 'F', '8'})) return ImageFormat::gif;
  if (starts({'I', 'I', 42, 0}) || starts({'M', 'M', 0, 42})) return ImageFormat::tiff;
  if (b.size() >= 12 && std::memcmp(b.data(), "RIFF", 4) == 0 && std::memcmp(b.data() + 8, "WEBP", 4) == 0)
    return ImageFormat::webp;
  return std::nullopt;
}

}  // namespace

bool Image::has_transparency() const {
  for (size_t i = 3; i < rgba.size(); i += 4)
    if (rgba[i] != 255) return true;
  return false;
}

std::optional<ImageFormat> image_format_from_name(std::string_view name) {
  std::string n = ascii_lowercase(name);
  if (!n.empty() && n.front() == '.') n.erase(0, 1);
  if (n == "png") return ImageFormat::png;
  if (n == "bmp") return ImageFormat::bmp;
  if (n == "jpg" || n == "jpeg") return ImageFormat::jpeg;
  if (n == "webp") return ImageFormat::webp;
  if (n == "gif") return ImageFormat::gif;
  if (n == "tif" || n == "tiff") return ImageFormat::tiff;
  return std::nullopt;
}

std::optional<ImageFormat> image_format_from_path(const std::filesystem::path& path) {
  return image_format_from_name(path.extension().string());
}

std::string_view image_format_name(ImageFormat format) {
  switch (format) {
    case ImageFormat::png:
      return "png";
    case ImageFormat::bmp:
      return "bmp";
    case ImageFormat::jpeg:
      return "jpeg";
    case ImageFormat::webp:
      return "webp";
    case ImageFormat::gif:
      return "gif";
    case ImageFormat::tiff:
      return "tiff";
  }
  return "png";
}

std::string_view image_format_extension(ImageFormat format) {
  switch (format) {
    case ImageFormat::jpeg:
      return "jpg";
    case ImageFormat::tiff:
      return "tif";
    default:
      return image_format_name(format);
  }
}

std::string_view image_mime_type(ImageFormat format) {
  switch (format) {
    case ImageFormat::png:
      return "image/png";
    case ImageFormat::bmp:
      return "image/bmp";
    case ImageFormat::jpeg:
      return "image/jpeg";
    case ImageFormat::webp:
      return "image/webp";
    case ImageFormat::gif:
      return "image/gif";
    case ImageFormat::tiff:
      return "image/tiff";
  }
  return "application/octet-stream";
}

// BMP and JPEG as the paper's tools read them: opaque. GIF's alpha is one bit and OIIO's writer
// handles it poorly, so GIF frames are written opaque too.
bool image_format_keeps_alpha(ImageFormat format) {
  return format == ImageFormat::png || format == ImageFormat::webp || format == ImageFormat::tiff;
}

Result<std::vector<uint8_t>> encode_image(const Image& image, ImageFormat format) {
  return encode_animation(std::span<const Image>(&image, 1), format, 1.0);
}

Result<std::vector<uint8_t>> encode_animation(std::span<const Image> frames, ImageFormat format, double fps) {
  if (frames.empty()) return Error{"encode: no frames"};
  const int width = frames[0].width, height = frames[0].height;
  for (const Image& frame : frames)
    if (frame.width != width || frame.height != height || frame.rgba.size() != size_t(width) * size_t(height) * 4)
      return Error{"encode: frames differ in size"};
  if (frames.size() > 1 && format != ImageFormat::gif && format != ImageFormat::tiff)
    return Error{"encode: " + std::string(image_format_name(format)) + " holds one image, not an animation"};

  if (format == ImageFormat::gif) {
    GifWriter writer(width, height, std::clamp(fps, 1.0, 120.0));
    for (const Image& frame : frames)
      if (Status s = writer.add(frame); !s.ok()) return s.error();
    return writer.finish();
  }

  if (format == ImageFormat::png) return png::encode(frames[0]);
  auto oiio = oiio_codecs();
  if (!oiio.ok()) return Error{"encode: " + oiio.error().message};
  return (*oiio)->encode(frames, format, fps);
}

Status write_image(const Image& image, const std::filesystem::path& path) {
  const auto format = image_format_from_path(path);
  if (!format) return Error{"cannot tell the image format of " + path.string() + " (use .png, .bmp, .jpg or .webp)"};
  auto bytes = encode_image(image, *format);
  if (!bytes.ok()) return bytes.error();
  return write_file(path, *bytes);
}

Result<std::vector<Image>> decode_frames(std::span<const uint8_t> bytes, size_t max_frames) {
  const auto format = sniff(bytes);
  if (!format) return Error{"decode: not a PNG, BMP, JPEG, GIF, TIFF or WebP image", ErrorCode::invalid_input};
  if (max_frames == 0) return Error{"decode: no frames asked for"};
  if (*format == ImageFormat::png) {
    auto image = png::decode(bytes);
    if (!image.ok()) return image.error();
    std::vector<Image> frames;
    frames.push_back(std::move(image).value());
    return frames;
  }
  auto oiio = oiio_codecs();
  if (!oiio.ok()) return Error{"decode: " + oiio.error().message};
  return (*oiio)->decode(bytes, *format, max_frames);
}

Result<Image> decode_image(std::span<const uint8_t> bytes) {
  auto frames = decode_frames(bytes, 1);
  if (!frames.ok()) return frames.error();
  return std::move(frames.value().front());
}

Result<Image> read_image(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{"cannot read " + path.string()};
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto image = decode_image(bytes);
  if (!image.ok()) return Error{path.string() + ": " + image.error().message};
  return image;
}

Result<ImageDifference> compare_images(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height)
    return Error{"images differ in size: " + std::to_string(a.width) + "x" + std::to_string(a.height) + " vs " +
                 std::to_string(b.width) + "x" + std::to_string(b.height)};
  ImageDifference difference;
  uint64_t sum = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i) {
    const int d = std::abs(int(a.rgba[i]) - int(b.rgba[i]));
    difference.max = std::max(difference.max, d);
    sum += uint64_t(d);
  }
  difference.mean = a.rgba.empty() ? 0.0 : double(sum) / double(a.rgba.size());
  return difference;
}

}  // namespace mien
