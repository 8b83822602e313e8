#include <gtest/gtest.h>

#include "mien/media/image.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

Image gradient(int w, int h, bool transparent) {
  Image image{w, h, std::vector<uint8_t>(size_t(w) * size_t(h) * 4)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = image.pixel(x, y);
      p[0] = uint8_t(x * 255 / (w - 1));
      p[1] = uint8_t(y * 255 / (h - 1));
      p[2] = 128;
      p[3] = transparent ? uint8_t((x + y) % 256) : 255;
    }
  return image;
}

TEST(Image, FormatNamesAndExtensions) {
  EXPECT_EQ(image_format_from_name("jpg"), ImageFormat::jpeg);
  EXPECT_EQ(image_format_from_name(".JPEG"), ImageFormat::jpeg);
  EXPECT_EQ(image_format_from_path("a/b.webp"), ImageFormat::webp);
  EXPECT_EQ(image_format_from_name("xyz"), std::nullopt);
  EXPECT_EQ(image_mime_type(ImageFormat::bmp), "image/bmp");
  EXPECT_EQ(image_format_extension(ImageFormat::jpeg), "jpg");
}

TEST(Image, LosslessFormatsRoundTripExactly) {
  const Image image = gradient(64, 48, false);
  for (ImageFormat format : {ImageFormat::png, ImageFormat::bmp, ImageFormat::tiff}) {
    auto bytes = encode_image(image, format);
    ASSERT_TRUE(bytes.ok()) << bytes.error().message;
    auto back = decode_image(*bytes);
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_EQ(back->width, 64);
    EXPECT_EQ(back->height, 48);
    EXPECT_EQ(back->rgba, image.rgba) << image_format_name(format);
  }
}

TEST(Image, PngAndWebpKeepAlpha) {
  const Image image = gradient(32, 32, true);
  auto png = decode_image(*encode_image(image, ImageFormat::png));
  EXPECT_EQ(png->rgba, image.rgba);
  auto webp = decode_image(*encode_image(image, ImageFormat::webp));
  ASSERT_TRUE(webp.ok());
  EXPECT_TRUE(webp->has_transparency());
}

TEST(Image, LossyFormatsStayClose) {
  const Image image = gradient(64, 64, false);
  for (ImageFormat format : {ImageFormat::jpeg, ImageFormat::webp}) {
    auto back = decode_image(*encode_image(image, format));
    ASSERT_TRUE(back.ok());
    auto difference = compare_images(image, *back);
    // Quality 90+ on a smooth gradient: a few levels on average.
    EXPECT_LT(difference->mean, 3.0) << image_format_name(format);
  }
}

TEST(Image, EncodedBytesStartWithTheFormatsMagic) {
  const Image image = gradient(16, 16, false);
  EXPECT_EQ((*encode_image(image, ImageFormat::png))[1], 'P');
  EXPECT_EQ((*encode_image(image, ImageFormat::bmp))[0], 'B');
  EXPECT_EQ((*encode_image(image, ImageFormat::jpeg))[0], 0xFF);
  EXPECT_EQ((*encode_image(image, ImageFormat::gif))[0], 'G');
}

TEST(Image, AnimationsHoldEveryFrame) {
  std::vector<Image> frames = {gradient(32, 32, false), gradient(32, 32, false)};
  frames[1].rgba[0] = 7;
  auto gif = encode_animation(frames, ImageFormat::gif, 25.0);
  ASSERT_TRUE(gif.ok()) << gif.error().message;
  EXPECT_EQ(encode_animation(frames, ImageFormat::png, 25).error().message,
            "encode: png holds one image, not an animation");
  std::vector<Image> mixed = {gradient(32, 32, false), gradient(16, 16, false)};
  EXPECT_EQ(encode_animation(mixed, ImageFormat::gif, 25).error().message, "encode: frames differ in size");
}

// PNGs other than our own RGBA (written by oiiotool: 8-bit grey, 16-bit RGB) decode to RGBA,
// as the textures of a user's avatar may be any of them.
TEST(Image, AnyKindOfPngDecodesToRgba) {
  for (const char* name : {"checker-gray8.png", "checker-rgb16.png"}) {
    auto image = read_image(test::source_dir() / "tests/data/png" / name);
    ASSERT_TRUE(image.ok()) << name << ": " << image.error().message;
    ASSERT_EQ(image->width, 16);
    ASSERT_EQ(image->height, 16);
    const uint8_t* a = image->pixel(0, 0);
    const uint8_t* b = image->pixel(4, 0);  // the next square of the 4-pixel checker
    EXPECT_EQ(a[0], a[1]) << name;
    EXPECT_EQ(a[1], a[2]) << name;
    EXPECT_EQ(a[3], 255) << name;
    EXPECT_EQ(std::abs(int(a[0]) - int(b[0])), 255) << name;
  }
  // A PNG cut short is an error, not a partial image.
  auto whole = encode_image(read_image(test::source_dir() / "core/data/eye.png").value(), ImageFormat::png);
  ASSERT_TRUE(whole.ok());
  const std::vector<uint8_t> cut(whole->begin(), whole->begin() + long(whole->size() / 2));
  EXPECT_FALSE(decode_image(cut).ok());
}

TEST(Image, DecodingGarbageIsAnError) {
  const std::vector<uint8_t> garbage = {1, 2, 3, 4, 5};
  EXPECT_EQ(decode_image(garbage).error().message, "decode: not a PNG, BMP, JPEG, GIF, TIFF or WebP image");
  EXPECT_EQ(decode_image(garbage).error().code, ErrorCode::invalid_input);
  const std::vector<uint8_t> truncated = {0x89, 'P', 'N', 'G', 13, 10, 26, 10, 0, 0};
  EXPECT_FALSE(decode_image(truncated).ok());
}

TEST(Image, CompareImages) {
  Image a = gradient(8, 8, false), b = a;
  b.rgba[0] = uint8_t(b.rgba[0] + 10);
  auto d = compare_images(a, b);
  EXPECT_EQ(d->max, 10);
  EXPECT_NEAR(d->mean, 10.0 / (8 * 8 * 4), 1e-12);
  EXPECT_FALSE(compare_images(a, gradient(4, 4, false)).ok());
}

}  // namespace
}  // namespace mien
