// The animated GIF writer: what a viewer shows (frames decoded in order by OpenImageIO, which
// composes each over the ones before), the file's timing and loop, and its errors.
#include <cmath>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "mien/media/gif_writer.hpp"
#include "mien/render/render.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

Image solid(int w, int h, uint8_t r, uint8_t g, uint8_t b) {
  Image image{w, h, std::vector<uint8_t>(size_t(w) * size_t(h) * 4, 255)};
  for (size_t p = 0; p < size_t(w) * size_t(h); ++p)
    image.rgba[p * 4] = r, image.rgba[p * 4 + 1] = g, image.rgba[p * 4 + 2] = b;
  return image;
}

// A smooth diagonal ramp in every channel: the case that bands without dithering.
Image ramp(int w, int h, int shift) {
  Image image = solid(w, h, 0, 0, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = image.pixel(x, y);
      p[0] = uint8_t((x + shift) * 255 / (w + shift));
      p[1] = uint8_t(y * 200 / h + 30);
      p[2] = uint8_t(((x + y) * 127) / (w + h) + 64);
    }
  return image;
}

// Graphic control extensions in file order: {delay in hundredths, transparent index or -1}.
std::vector<std::pair<int, int>> controls(const std::vector<uint8_t>& gif) {
  std::vector<std::pair<int, int>> out;
  for (size_t p = 0; p + 7 < gif.size(); ++p)
    if (gif[p] == 0x21 && gif[p + 1] == 0xF9 && gif[p + 2] == 4) {
      const int delay = gif[p + 4] | (gif[p + 5] << 8);
      out.emplace_back(delay, (gif[p + 3] & 1) ? gif[p + 6] : -1);
      p += 7;
    }
  return out;
}

std::vector<uint8_t> encode(const std::vector<Image>& frames, double fps) {
  GifWriter writer(frames.front().width, frames.front().height, fps);
  for (const Image& frame : frames) EXPECT_TRUE(writer.add(frame).ok());
  auto bytes = writer.finish();
  EXPECT_TRUE(bytes.ok()) << bytes.error().message;
  return bytes.ok() ? *bytes : std::vector<uint8_t>{};
}

ImageDifference rgb_difference(const Image& a, Image b) {
  for (size_t p = 0; p < b.rgba.size(); p += 4) b.rgba[p + 3] = a.rgba[p + 3];  // GIF frames are opaque
  return *compare_images(a, b);
}

TEST(GifWriter, ViewersSeeEveryFrameCloseToItsSource) {
  std::vector<Image> frames = {ramp(64, 48, 0), ramp(64, 48, 0), ramp(64, 48, 9), solid(64, 48, 200, 40, 40)};
  frames[1].pixel(10, 10)[0] ^= 0x80;  // a one-pixel change
  const std::vector<uint8_t> gif = encode(frames, 25);
  auto decoded = decode_frames(gif);
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  ASSERT_EQ(decoded->size(), frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    const ImageDifference d = rgb_difference(frames[f], (*decoded)[f]);
    // A ramp in all three channels has ~3000 colours for 255 palette entries: measured 4.1 levels
    // mean, 42 at most. A wrong palette or a lost frame is off by tens of levels on average.
    EXPECT_LT(d.mean, 6.0) << "frame " << f;
    EXPECT_LE(d.max, 56) << "frame " << f;
  }
  // The changed pixel is exact enough to tell from its neighbour in the decoded frame.
  EXPECT_GT(std::abs(int((*decoded)[1].pixel(10, 10)[0]) - int((*decoded)[0].pixel(10, 10)[0])), 64);
}

TEST(GifWriter, UnchangedPixelsCostNothing) {
  const Image still = ramp(128, 128, 0);
  const size_t one = encode({still}, 25).size();
  const size_t many = encode({still, still, still, still, still}, 25).size();
  // Each repeated frame is one transparent pixel: a control block, a descriptor, a tiny palette.
  EXPECT_LT(many - one, 4u * 40u);
  auto decoded = decode_frames(encode({still, still, still}, 25));
  ASSERT_TRUE(decoded.ok());
  EXPECT_LT(rgb_difference(still, decoded->back()).mean, 6.0);
}

TEST(GifWriter, LoopsForeverAndKeepsThePaceOfItsFps) {
  const std::vector<Image> frames(30, solid(16, 16, 10, 20, 30));
  const std::vector<uint8_t> gif = encode(frames, 30);
  const std::string text(gif.begin(), gif.end());
  EXPECT_EQ(text.substr(0, 6), "GIF89a");
  const size_t loop = text.find("NETSCAPE2.0");
  ASSERT_NE(loop, std::string::npos);
  EXPECT_EQ(text.substr(loop + 11, 5), std::string("\x03\x01\x00\x00\x00", 5)) << "loop count 0 = forever";
  const auto blocks = controls(gif);
  ASSERT_EQ(blocks.size(), 30u);
  int total = 0;
  for (const auto& [delay, transparent] : blocks) {
    EXPECT_TRUE(delay == 3 || delay == 4) << delay;
    total += delay;
  }
  EXPECT_EQ(total, 100) << "30 frames at 30 fps take one second";
  EXPECT_EQ(blocks.front().second, -1) << "the first frame is opaque";
  EXPECT_GE(blocks.back().second, 0) << "later frames keep what did not change";
  // Browsers slow delays under 2 hundredths to 10: faster rates are written as 50 fps.
  for (const auto& [delay, transparent] : controls(encode(std::vector<Image>(5, solid(16, 16, 0, 0, 0)), 120)))
    EXPECT_EQ(delay, 2);
  for (const auto& [delay, transparent] : controls(encode(std::vector<Image>(4, solid(16, 16, 0, 0, 0)), 10)))
    EXPECT_EQ(delay, 10);
}

TEST(GifWriter, ARenderedFaceSurvives) {
  auto renderer = Renderer::create(test::default_model());
  ASSERT_TRUE(renderer.ok()) << renderer.error().message;
  const Scene scene = default_scene(*test::default_model());
  auto open = (*renderer)->render_parameters(test::with((*renderer)->model(), {{"jawangle", 14}, {"yangle", 20}}),
                                             scene, 160, 160);
  auto turned = (*renderer)->render_parameters(test::with((*renderer)->model(), {{"smile", 1}, {"yangle", -25}}), scene,
                                               160, 160);
  ASSERT_TRUE(open.ok() && turned.ok());
  auto decoded = decode_frames(encode({*open, *turned}, 25));
  ASSERT_TRUE(decoded.ok());
  ASSERT_EQ(decoded->size(), 2u);
  // Shaded skin needs far fewer colours than a ramp: well under two levels on average.
  EXPECT_LT(rgb_difference(*open, (*decoded)[0]).mean, 1.5);
  EXPECT_LT(rgb_difference(*turned, (*decoded)[1]).mean, 1.5);
}

TEST(GifWriter, WritersOnSeveralThreadsAgreeWithOneThread) {
  // giflib's median cut keeps state in a static; the writer serialises it.
  std::vector<Image> frames;
  for (int i = 0; i < 6; ++i) frames.push_back(ramp(96, 96, i * 5));
  const std::vector<uint8_t> expected = encode(frames, 25);
  std::vector<std::vector<uint8_t>> results(4);
  std::vector<std::thread> threads;
  for (auto& result : results) threads.emplace_back([&] { result = encode(frames, 25); });
  for (auto& t : threads) t.join();
  for (const auto& result : results) EXPECT_EQ(result, expected);
}

TEST(GifWriter, Errors) {
  GifWriter writer(32, 32, 25);
  EXPECT_EQ(writer.finish().error().message, "encode: no frames");
  GifWriter sized(32, 32, 25);
  ASSERT_TRUE(sized.add(solid(32, 32, 1, 2, 3)).ok());
  EXPECT_EQ(sized.add(solid(16, 16, 1, 2, 3)).error().message, "encode: frames differ in size");
  EXPECT_EQ(sized.add(solid(32, 32, 1, 2, 3)).error().message, "encode: frames differ in size") << "errors stick";
  EXPECT_FALSE(sized.finish().ok());
  GifWriter done(8, 8, 25);
  ASSERT_TRUE(done.add(solid(8, 8, 0, 0, 0)).ok());
  ASSERT_TRUE(done.finish().ok());
  EXPECT_FALSE(done.add(solid(8, 8, 0, 0, 0)).ok());
  EXPECT_FALSE(done.finish().ok());
  EXPECT_EQ(GifWriter(8, 8, 0.5).add(solid(8, 8, 0, 0, 0)).error().message, "encode: gif: fps must be 1..120");
  EXPECT_EQ(GifWriter(0, 8, 25).add(solid(8, 8, 0, 0, 0)).error().message,
            "encode: gif: the size must be 1..65535 pixels a side");
}

}  // namespace
}  // namespace mien
