// libmien_oiio.so: the image formats that need OpenImageIO, loaded by io/oiio_loader.cpp the
// first time one is used. It uses nothing of libmien_core but its header-only types.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "media/oiio_codecs.hpp"

namespace mien {
namespace {

// OpenImageIO picks its writer by file name; these names never touch the disk (ioproxy).
std::string proxy_name(ImageFormat format) {
  switch (format) {
    case ImageFormat::png:
      return "memory.png";
    case ImageFormat::bmp:
      return "memory.bmp";
    case ImageFormat::jpeg:
      return "memory.jpg";
    case ImageFormat::webp:
      return "memory.webp";
    case ImageFormat::gif:
      return "memory.gif";
    case ImageFormat::tiff:
      return "memory.tif";
  }
  return "memory.png";
}

// Images larger than this on either side are refused (textures are at most 4096 pixels).
constexpr int kMaxDecodedSide = 8192;

// BMP and JPEG as the paper's tools read them: opaque (mien::image_format_keeps_alpha).
bool keeps_alpha(ImageFormat format) {
  return format == ImageFormat::png || format == ImageFormat::webp || format == ImageFormat::tiff;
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
  channels = keeps_alpha(format) ? 4 : 3;
  if (channels == 4) return image.rgba;
  std::vector<uint8_t> rgb(size_t(image.width) * size_t(image.height) * 3);
  for (size_t i = 0, j = 0; i < image.rgba.size(); i += 4, j += 3) std::memcpy(&rgb[j], &image.rgba[i], 3);
  return rgb;
}

Result<std::vector<uint8_t>> encode(std::span<const Image> frames, ImageFormat format, double fps) {
  const int width = frames[0].width, height = frames[0].height;
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput proxy(bytes);
  auto out = OIIO::ImageOutput::create(proxy_name(format), &proxy);
  if (!out) return Error{"encode: OpenImageIO cannot write " + proxy_name(format)};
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

Result<std::vector<Image>> decode(std::span<const uint8_t> bytes, ImageFormat known, size_t max_frames) {
  const std::optional<ImageFormat> format = known;
  OIIO::Filesystem::IOMemReader proxy(bytes.data(), bytes.size());
  auto in = OIIO::ImageInput::create(proxy_name(*format), false, nullptr, &proxy);
  if (!in) return Error{"decode: OpenImageIO cannot read " + proxy_name(*format)};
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
    if (spec.width <= 0 || spec.height <= 0 || spec.width > kMaxDecodedSide || spec.height > kMaxDecodedSide)
      return Error{"decode: image size out of range"};
    if (spec.nchannels < 1 || spec.nchannels > 4) return Error{"decode: not 1 to 4 channels"};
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

// OpenImageIO's readers can throw (a GIF with impossible dimensions, found by fuzzing: length_error
// from its frame buffer); every way out of the plugin is a Result.
Result<std::vector<uint8_t>> encode_guarded(std::span<const Image> frames, ImageFormat format, double fps) {
  try {
    return encode(frames, format, fps);
  } catch (const std::exception& e) {
    return Error{std::string("encode: ") + e.what()};
  }
}

Result<std::vector<Image>> decode_guarded(std::span<const uint8_t> bytes, ImageFormat format, size_t max_frames) {
  try {
    return decode(bytes, format, max_frames);
  } catch (const std::exception& e) {
    return Error{std::string("decode: ") + e.what()};
  }
}

const OiioCodecs kCodecs = {encode_guarded, decode_guarded};

}  // namespace
}  // namespace mien

extern "C" __attribute__((visibility("default"))) const mien::OiioCodecs* mien_oiio_codecs() {
  return &mien::kCodecs;
}
