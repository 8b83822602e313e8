// Animated GIFs, written frame by frame into memory with giflib.
//
// Each frame gets its own palette (giflib's median cut over the pixels that changed since the
// previous frame), with a 4×4 ordered dither that stays in place from frame to frame, so smooth
// shading does not band and still areas do not crawl. Unchanged pixels are transparent and each
// frame is cropped to the rectangle that changed: a face talking in front of a plain background
// costs little per frame. The file loops forever.
//
// Why not OpenImageIO's GIF writer, which every other format uses: it dithers every pixel of
// every frame through a k-d tree and spent ~23 ms on a 256×256 frame here, four times the
// render (docs/performance.md). GIFs are still read back through OpenImageIO.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/media/image.hpp"

namespace mien {

class GifWriter {
 public:
  // fps in [1, 120]. GIF delays are whole hundredths of a second: frame n starts at
  // round(100·n / fps), so 30 fps alternates 3 and 4 hundredths and keeps its pace. Browsers
  // slow delays under 2 hundredths to 10, so rates above 50 fps are written as 50.
  GifWriter(int width, int height, double fps);
  ~GifWriter();
  GifWriter(GifWriter&&) noexcept;
  GifWriter& operator=(GifWriter&&) noexcept;

  // Appends one frame; it must have the writer's size. An error is sticky: later calls fail too.
  Status add(const Image& frame);
  // Ends the file and hands over its bytes; the writer is spent afterwards.
  Result<std::vector<uint8_t>> finish();

  long frames() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace mien
