#include "core/image.h"

#include <gtest/gtest.h>

#include "core/video.h"

namespace vicx {
namespace {

Image Gradient(int w, int h) {
  Image img(w, h, 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = img.row(y) + 3 * x;
      p[0] = uint8_t(x * 7);
      p[1] = uint8_t(y * 11);
      p[2] = uint8_t(x + y);
    }
  }
  return img;
}

TEST(Image, PngRoundTripIsLossless) {
  const Image img = Gradient(37, 21);
  auto png = EncodePng(img);
  ASSERT_TRUE(png.ok());
  auto back = DecodePng(*png);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->width, 37);
  EXPECT_EQ(back->height, 21);
  EXPECT_EQ(back->pixels, img.pixels);  // RGB order preserved (no BGR swap leaks)
}

TEST(Image, DecodeRejectsGarbage) {
  EXPECT_EQ(DecodePng("").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodePng("\x89PNG garbage").status().code(), absl::StatusCode::kInvalidArgument);
  auto png = EncodePng(Gradient(8, 8));
  EXPECT_FALSE(DecodePng(png->substr(0, png->size() / 2)).ok());
}

TEST(Image, EncodeRejectsInconsistentImage) {
  Image img(4, 4, 3);
  img.pixels.resize(5);
  EXPECT_FALSE(EncodePng(img).ok());
}

TEST(Image, TilePlacesImagesInRows) {
  Image a(2, 1, 3), b(2, 1, 3), c(2, 1, 3);
  a.pixels.assign(6, 10);
  b.pixels.assign(6, 20);
  c.pixels.assign(6, 30);
  const Image t = TileImages({&a, &b, &c}, 2);
  ASSERT_EQ(t.width, 4);
  ASSERT_EQ(t.height, 2);
  EXPECT_EQ(t.row(0)[0], 10);
  EXPECT_EQ(t.row(0)[6], 20);
  EXPECT_EQ(t.row(1)[0], 30);
  EXPECT_EQ(t.row(1)[6], 0);  // padding
}

}  // namespace
}  // namespace vicx
