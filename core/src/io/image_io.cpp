#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "mien/gif_writer.hpp"
#include "mien/file_io.hpp"
#include "mien/image.hpp"

namespace mien {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return out;
}

// OpenImageIO picks its writer by file name; these names never touch the disk (ioproxy).
std::string proxy_name(ImageFormat format) {
  return "memory." + std::string(image_format_extension(format));
}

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

void configure(OIIO::ImageSpec& spec, ImageFormat format) {
  switch (format) {
    case ImageFormat::png:
      spec.attribute("png:compressionLevel", kPngCompressionLevel);
      spec.attribute("png:filter", 8);  // PNG_FILTER_NONE
      break;
    case ImageFormat::jpeg:
      spec.attribute("Compression", "jpeg:" + std::to_string(kJpegQuality));
      break;
    case ImageFormat::webp:
      spec.attribute("Compression", "webp:" + std::to_string(kWebpQuality));
      break;
    default:
      break;
  }
}

// Formats without alpha get the colour channels only.
std::vector<uint8_t> channels_for(const Image& image, ImageFormat format, int& channels) {
  channels = image_format_keeps_alpha(format) ? 4 : 3;
  if (channels == 4) return image.rgba;
  std::vector<uint8_t> rgb(size_t(image.width) * size_t(image.height) * 3);
  for (size_t i = 0, j = 0; i < image.rgba.size(); i += 4, j += 3) std::memcpy(&rgb[j], &image.rgba[i], 3);
  return rgb;
}

}  // namespace

bool Image::has_transparency() const {
  for (size_t i = 3; i < rgba.size(); i += 4)
    if (rgba[i] != 255) return true;
  return false;
}

std::optional<ImageFormat> image_format_from_name(std::string_view name) {
  std::string n = lower(name);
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

  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput proxy(bytes);
  auto out = OIIO::ImageOutput::create(proxy_name(format), &proxy);
  if (!out) return Error{"encode: OpenImageIO cannot write " + std::string(image_format_name(format))};
  int channels = 4;
  std::vector<uint8_t> first = channels_for(frames[0], format, channels);
  OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
  if (channels == 4) {
    spec.alpha_channel = 3;
    spec.attribute("oiio:UnassociatedAlpha", 1);  // our pixels carry straight alpha
  }
  configure(spec, format);
  if (frames.size() > 1) {
    // FramesPerSecond is a rational; GIF stores delays in hundredths of a second.
    const int numerator = int(std::lround(fps * 100.0));
    spec.attribute("FramesPerSecond", OIIO::TypeRational, std::array<int, 2>{numerator, 100}.data());
    spec.attribute("oiio:LoopCount", 0);  // loop forever
    spec.attribute("gif:LoopCount", 0);
  }
  if (frames.size() == 1) {
    if (!out->open(proxy_name(format), spec)) return Error{"encode: " + out->geterror()};
    if (!out->write_image(OIIO::TypeDesc::UINT8, first.data())) return Error{"encode: " + out->geterror()};
  } else {
    if (!out->supports("multiimage")) return Error{"encode: this format cannot hold several frames"};
    std::vector<OIIO::ImageSpec> specs(frames.size(), spec);
    if (!out->open(proxy_name(format), int(specs.size()), specs.data())) return Error{"encode: " + out->geterror()};
    for (size_t f = 0; f < frames.size(); ++f) {
      if (f > 0 && !out->open(proxy_name(format), spec, OIIO::ImageOutput::AppendSubimage))
        return Error{"encode: " + out->geterror()};
      const std::vector<uint8_t> pixels = f == 0 ? first : channels_for(frames[f], format, channels);
      if (!out->write_image(OIIO::TypeDesc::UINT8, pixels.data())) return Error{"encode: " + out->geterror()};
    }
  }
  if (!out->close()) return Error{"encode: " + out->geterror()};
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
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
  if (!format) return Error{"decode: not a PNG, BMP, JPEG, GIF, TIFF or WebP image"};
  OIIO::Filesystem::IOMemReader proxy(bytes.data(), bytes.size());
  auto in = OIIO::ImageInput::create(proxy_name(*format), false, nullptr, &proxy);
  if (!in) return Error{"decode: OpenImageIO cannot read " + std::string(image_format_name(*format))};
  OIIO::ImageSpec opened, config;
  OIIO::Filesystem::IOProxy* proxy_pointer = &proxy;
  config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy_pointer);
  config.attribute("oiio:UnassociatedAlpha", 1);  // keep straight alpha, do not premultiply
  if (!in->open(proxy_name(*format), opened, config)) return Error{"decode: " + in->geterror()};
  std::vector<Image> frames;
  // Frames in order: OpenImageIO composes a GIF frame over the ones before it only when it has
  // read them.
  for (int subimage = 0; frames.size() < max_frames && in->seek_subimage(subimage, 0); ++subimage) {
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.width > 16384 || spec.height > 16384)
      return Error{"decode: image size out of range"};
    std::vector<uint8_t> pixels(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
    if (!in->read_image(subimage, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, pixels.data()))
      return Error{"decode: " + in->geterror()};
    Image image;
    image.width = spec.width;
    image.height = spec.height;
    image.rgba.resize(size_t(spec.width) * size_t(spec.height) * 4);
    const int n = spec.nchannels;
    for (size_t p = 0; p < size_t(spec.width) * size_t(spec.height); ++p) {
      const uint8_t* src = &pixels[p * size_t(n)];
      uint8_t* dst = &image.rgba[p * 4];
      dst[0] = src[0];
      dst[1] = n >= 3 ? src[1] : src[0];
      dst[2] = n >= 3 ? src[2] : src[0];
      dst[3] = n == 4 ? src[3] : (n == 2 ? src[1] : 255);
    }
    frames.push_back(std::move(image));
  }
  in->close();
  if (frames.empty()) return Error{"decode: no image in the file"};
  return frames;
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
