#include "mien/media/gif_writer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <mutex>
#include <string>

#include <gif_lib.h>

namespace mien {
namespace {

// giflib's median cut keeps its sort axis in a file-level static (quantize.c), so two frames
// must not be quantized at once. It is ~1 ms of a frame; exports still overlap everything else.
std::mutex quantize_mutex;

// 4×4 Bayer matrix as offsets of -4..3 levels: the quantizer works on 5 bits per channel (cells
// 8 levels wide), so the pattern spreads each pixel between neighbouring cells in proportion.
constexpr std::array<int, 16> kBayer = {0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5};
int dither_offset(int x, int y) {
  return kBayer[size_t((y & 3) * 4 + (x & 3))] / 2 - 4;
}
uint8_t clamp_level(int v) {
  return uint8_t(std::clamp(v, 0, 255));
}

int append_bytes(GifFileType* gif, const GifByteType* data, int length) {
  auto* out = static_cast<std::vector<uint8_t>*>(gif->UserData);
  out->insert(out->end(), data, data + length);
  return length;
}

std::string gif_error(const char* what, int code) {
  const char* text = GifErrorString(code);
  return std::string("encode: gif: ") + what + (text ? std::string(": ") + text : std::string());
}

}  // namespace

struct GifWriter::State {
  int width = 0, height = 0;
  double fps = 25.0;
  std::vector<uint8_t> bytes;
  GifFileType* gif = nullptr;
  long frames = 0;
  long elapsed_hundredths = 0;    // where the next frame starts
  std::string error;              // sticky: the first failure
  std::vector<uint8_t> previous;  // the last frame's RGBA, for the change mask
  // Scratch, reused from frame to frame.
  std::vector<GifByteType> red, green, blue, quantized, indices, changed_rgb;

  ~State() {
    if (gif) {
      int code = 0;
      EGifCloseFile(gif, &code);
    }
  }

  Status fail(std::string message) {
    if (error.empty()) error = std::move(message);
    return Error{error};
  }

  Status open() {
    int code = 0;
    gif = EGifOpen(&bytes, append_bytes, &code);
    if (!gif) return fail(gif_error("cannot start", code));
    EGifSetGifVersion(gif, true);  // GIF89a: delays, transparency, the loop extension
    if (EGifPutScreenDesc(gif, width, height, 8, 0, nullptr) == GIF_ERROR) return fail(gif_error("screen", gif->Error));
    // NETSCAPE2.0 application extension: loop count 0 = forever.
    static const GifByteType kLoopForever[3] = {1, 0, 0};
    if (EGifPutExtensionLeader(gif, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
        EGifPutExtensionBlock(gif, 11, "NETSCAPE2.0") == GIF_ERROR ||
        EGifPutExtensionBlock(gif, 3, kLoopForever) == GIF_ERROR || EGifPutExtensionTrailer(gif) == GIF_ERROR)
      return fail(gif_error("loop extension", gif->Error));
    return Status::success();
  }

  int next_delay() {
    const double per_frame = std::max(100.0 / fps, 2.0);
    const long end = std::lround(double(frames + 1) * per_frame);
    const int delay = int(std::max(end - elapsed_hundredths, 2L));
    elapsed_hundredths += delay;
    return delay;
  }

  Status add(const Image& frame) {
    if (!error.empty()) return Error{error};
    if (frame.width != width || frame.height != height || frame.rgba.size() != size_t(width) * size_t(height) * 4)
      return fail("encode: frames differ in size");
    if (!gif)
      if (Status s = open(); !s.ok()) return s;

    // The rectangle of pixels whose colour changed since the last frame (all of the first).
    int x0 = 0, y0 = 0, x1 = width - 1, y1 = height - 1;
    const bool first = previous.empty();
    auto changed = [&](size_t p) { return first || std::memcmp(&frame.rgba[p * 4], &previous[p * 4], 3) != 0; };
    if (!first) {
      x0 = width, y0 = height, x1 = -1, y1 = -1;
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
          if (changed(size_t(y) * size_t(width) + size_t(x))) {
            x0 = std::min(x0, x), x1 = std::max(x1, x);
            y0 = std::min(y0, y), y1 = std::max(y1, y);
          }
      if (x1 < 0) x0 = y0 = x1 = y1 = 0;  // nothing changed: one transparent pixel holds the time
    }
    const int w = x1 - x0 + 1, h = y1 - y0 + 1;

    // The changed pixels, dithered, in scan order.
    red.clear(), green.clear(), blue.clear(), changed_rgb.clear();
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const size_t p = size_t(y) * size_t(width) + size_t(x);
        if (!changed(p)) continue;
        const int d = dither_offset(x, y);
        const uint8_t* c = &frame.rgba[p * 4];
        changed_rgb.insert(changed_rgb.end(), c, c + 3);
        red.push_back(clamp_level(c[0] + d));
        green.push_back(clamp_level(c[1] + d));
        blue.push_back(clamp_level(c[2] + d));
      }

    // One palette slot stays free for the transparent index.
    int colors = 255;
    std::array<GifColorType, 256> palette{};
    quantized.resize(std::max<size_t>(red.size(), 1));
    if (!red.empty()) {
      std::lock_guard lock(quantize_mutex);
      if (GifQuantizeBuffer(unsigned(red.size()), 1, &colors, red.data(), green.data(), blue.data(), quantized.data(),
                            palette.data()) == GIF_ERROR)
        return fail("encode: gif: out of memory while building a palette");
    } else {
      colors = 0;
    }
    // giflib's entries are unweighted means of its 5-bit cells; the mean of the pixels each
    // entry stands for is closer (no grey specks where a box spans skin and iris colours).
    std::array<std::array<long, 4>, 256> sums{};
    for (size_t k = 0; k < changed_rgb.size() / 3; ++k) {
      auto& sum = sums[quantized[k]];
      sum[0] += changed_rgb[k * 3], sum[1] += changed_rgb[k * 3 + 1], sum[2] += changed_rgb[k * 3 + 2], ++sum[3];
    }
    for (int c = 0; c < colors; ++c) {
      const auto& sum = sums[size_t(c)];
      if (sum[3] == 0) continue;
      palette[size_t(c)] = {GifByteType((sum[0] + sum[3] / 2) / sum[3]), GifByteType((sum[1] + sum[3] / 2) / sum[3]),
                            GifByteType((sum[2] + sum[3] / 2) / sum[3])};
    }
    const int transparent = colors;
    int bits = 1;
    while ((1 << bits) < colors + 1) ++bits;

    indices.resize(size_t(w) * size_t(h));
    size_t next = 0, i = 0;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x, ++i)
        indices[i] = changed(size_t(y) * size_t(width) + size_t(x)) ? quantized[next++] : GifByteType(transparent);

    GraphicsControlBlock control{};
    control.DisposalMode = DISPOSE_DO_NOT;  // keep the last frame under this one's transparent pixels
    control.UserInputFlag = false;
    control.DelayTime = next_delay();
    control.TransparentColor = first ? NO_TRANSPARENT_COLOR : transparent;
    GifByteType extension[4];
    const size_t length = EGifGCBToExtension(&control, extension);
    ColorMapObject* map = GifMakeMapObject(1 << bits, palette.data());
    if (!map) return fail("encode: gif: out of memory");
    const bool ok = EGifPutExtension(gif, GRAPHICS_EXT_FUNC_CODE, int(length), extension) != GIF_ERROR &&
                    EGifPutImageDesc(gif, x0, y0, w, h, false, map) != GIF_ERROR &&
                    EGifPutLine(gif, indices.data(), w * h) != GIF_ERROR;
    GifFreeMapObject(map);
    if (!ok) return fail(gif_error("frame", gif->Error));

    previous = frame.rgba;
    ++frames;
    return Status::success();
  }
};

GifWriter::GifWriter(int width, int height, double fps) : state_(std::make_unique<State>()) {
  state_->width = width;
  state_->height = height;
  state_->fps = fps;
  if (width < 1 || height < 1 || width > 65535 || height > 65535)
    state_->error = "encode: gif: the size must be 1..65535 pixels a side";
  else if (!(fps >= 1.0 && fps <= 120.0))
    state_->error = "encode: gif: fps must be 1..120";
}
GifWriter::~GifWriter() = default;
GifWriter::GifWriter(GifWriter&&) noexcept = default;
GifWriter& GifWriter::operator=(GifWriter&&) noexcept = default;

Status GifWriter::add(const Image& frame) {
  return state_->add(frame);
}

long GifWriter::frames() const {
  return state_->frames;
}

Result<std::vector<uint8_t>> GifWriter::finish() {
  State& s = *state_;
  if (!s.error.empty()) return Error{s.error};
  if (s.frames == 0) return Error{"encode: no frames"};
  int code = 0;
  const int result = EGifCloseFile(s.gif, &code);  // writes the trailer and frees giflib's state
  s.gif = nullptr;
  if (result == GIF_ERROR) return Error{gif_error("cannot finish", code)};
  s.error = "encode: gif: the writer has finished";
  return std::move(s.bytes);
}

}  // namespace mien
