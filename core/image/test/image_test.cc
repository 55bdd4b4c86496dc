#include "core/image/image.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/image/video.h"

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

TEST(Image, TheHeaderSizeIsCheckedBeforeDecoding) {
  auto png = EncodePng(Gradient(37, 21));
  ASSERT_TRUE(png.ok());
  auto size = PeekImageSize(*png);
  ASSERT_TRUE(size.ok()) << size.status();
  EXPECT_EQ(size->width, 37);
  EXPECT_EQ(size->height, 21);
  // A PNG whose header claims 30000 x 30000 (2.7 GB of RGB, under OpenCV's own pixel limit) is
  // refused before anything is allocated.
  std::string bomb = *png;
  const char big[8] = {0, 0, 0x75, 0x30, 0, 0, 0x75, 0x30};
  bomb.replace(16, 8, big, 8);
  auto refused = DecodePng(bomb);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("30000x30000, larger than 8192"),
            absl::string_view::npos)
      << refused.status();
  EXPECT_NE(DecodePng(*png, 32).status().message().find("larger than 32"), absl::string_view::npos);
  // JPEG: SOI, an APP0 segment, then SOF0 with height 300 and width 500.
  const std::string jpeg("\xFF\xD8\xFF\xE0\x00\x06JFIF\xFF\xC0\x00\x11\x08\x01\x2C\x01\xF4\x03",
                         20);
  size = PeekImageSize(jpeg);
  ASSERT_TRUE(size.ok()) << size.status();
  EXPECT_EQ(size->width, 500);
  EXPECT_EQ(size->height, 300);
  EXPECT_FALSE(PeekImageSize(jpeg.substr(0, 12)).ok());  // cut before the frame header
  EXPECT_FALSE(PeekImageSize("GIF89a").ok());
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

// A black image with a white square [x0, x0 + side) x [y0, y0 + side).
Image WhiteSquare(int w, int h, int channels, int x0, int y0, int side) {
  Image img(w, h, channels);
  for (int y = y0; y < y0 + side; ++y)
    std::fill_n(img.row(y) + channels * x0, channels * side, 255);
  return img;
}

struct Extent {
  int count = 0, x_min = 1 << 30, x_max = -1, y_min = 1 << 30, y_max = -1;
  bool binary = true;  // every pixel is 0 or 255 in every channel
};

Extent NonBlack(const Image& img) {
  Extent e;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      const uint8_t* p = img.row(y) + img.channels * x;
      bool lit = false;
      for (int c = 0; c < img.channels; ++c) {
        lit |= p[c] != 0;
        e.binary &= p[c] == 0 || p[c] == 255;
      }
      if (!lit) continue;
      ++e.count;
      e.x_min = std::min(e.x_min, x);
      e.x_max = std::max(e.x_max, x);
      e.y_min = std::min(e.y_min, y);
      e.y_max = std::max(e.y_max, y);
    }
  }
  return e;
}

bool White(const Image& img, int x, int y) {
  const uint8_t* p = img.row(y) + img.channels * x;
  return std::all_of(p, p + img.channels, [](uint8_t v) { return v == 255; });
}

TEST(MorphArm, GrowsBySomePixelsOnEachSide) {
  for (int channels : {3, 1}) {
    for (int r : {1, 2, 4}) {
      const Image sq = WhiteSquare(64, 48, channels, 20, 15, 10);
      auto grown = MorphArm(sq, r);
      ASSERT_TRUE(grown.ok()) << grown.status();
      ASSERT_EQ(grown->width, 64);
      ASSERT_EQ(grown->height, 48);
      ASSERT_EQ(grown->channels, channels);
      const Extent e = NonBlack(*grown);
      SCOPED_TRACE(::testing::Message() << "r " << r << " channels " << channels);
      EXPECT_TRUE(e.binary);
      EXPECT_EQ(e.x_min, 20 - r);
      EXPECT_EQ(e.x_max, 29 + r);
      EXPECT_EQ(e.y_min, 15 - r);
      EXPECT_EQ(e.y_max, 24 + r);
      // The square plus a band of r on each side; the elliptical kernel rounds the corners.
      const int box = (10 + 2 * r) * (10 + 2 * r);
      EXPECT_LE(e.count, box);
      EXPECT_GE(e.count, box - 4 * r * r);
      EXPECT_GT(e.count, 10 * 10 + 4 * 10 * r - 1);
      // The side bands are solid, the original square is still white.
      for (int k = 0; k < 10; ++k) {
        EXPECT_TRUE(White(*grown, 20 - r, 15 + k));
        EXPECT_TRUE(White(*grown, 29 + r, 15 + k));
        EXPECT_TRUE(White(*grown, 20 + k, 15 - r));
        EXPECT_TRUE(White(*grown, 20 + k, 24 + r));
      }
      for (int y = 15; y < 25; ++y) {
        for (int x = 20; x < 30; ++x) ASSERT_TRUE(White(*grown, x, y));
      }
    }
  }
}

TEST(MorphArm, ShrinksBySomePixelsOnEachSide) {
  for (int channels : {3, 1}) {
    for (int r : {1, 3}) {
      const Image sq = WhiteSquare(64, 48, channels, 20, 15, 10);
      auto shrunk = MorphArm(sq, -r);
      ASSERT_TRUE(shrunk.ok()) << shrunk.status();
      const Extent e = NonBlack(*shrunk);
      SCOPED_TRACE(::testing::Message() << "r " << r << " channels " << channels);
      EXPECT_TRUE(e.binary);
      // A square eroded by a kernel r pixels long on each axis: the square r pixels smaller.
      EXPECT_EQ(e.count, (10 - 2 * r) * (10 - 2 * r));
      EXPECT_EQ(e.x_min, 20 + r);
      EXPECT_EQ(e.x_max, 29 - r);
      EXPECT_EQ(e.y_min, 15 + r);
      EXPECT_EQ(e.y_max, 24 - r);
    }
  }
  // Shrinking more than half the side leaves nothing.
  auto gone = MorphArm(WhiteSquare(64, 48, 3, 20, 15, 10), -6);
  ASSERT_TRUE(gone.ok());
  EXPECT_EQ(NonBlack(*gone).count, 0);
}

TEST(MorphArm, ZeroIsIdentityAndBlackStaysBlack) {
  Image img = Gradient(37, 21);
  auto same = MorphArm(img, 0);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->pixels, img.pixels);
  EXPECT_EQ(same->width, 37);
  for (int r : {-16, -3, 3, 16}) {
    for (int channels : {1, 3}) {
      const Image black(40, 30, channels);
      auto out = MorphArm(black, r);
      ASSERT_TRUE(out.ok()) << out.status();
      EXPECT_EQ(out->pixels, black.pixels) << "r " << r;
    }
  }
  // Far from the square the background stays black after growing.
  auto grown = MorphArm(WhiteSquare(64, 48, 3, 20, 15, 10), 16);
  ASSERT_TRUE(grown.ok());
  EXPECT_EQ(grown->row(47)[3 * 63], 0);
  EXPECT_EQ(grown->row(0)[0], 0);
  EXPECT_TRUE(White(*grown, 4, 20));  // 16 left of the square
}

TEST(MorphArm, RejectsBadRadiusAndMalformedImages) {
  const Image sq = WhiteSquare(32, 32, 3, 10, 10, 8);
  for (int r : {17, -17, 1000, -1000}) {
    auto out = MorphArm(sq, r);
    EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument) << r;
    EXPECT_NE(out.status().message().find("radius"), absl::string_view::npos);
  }
  EXPECT_TRUE(MorphArm(sq, 16).ok());
  EXPECT_TRUE(MorphArm(sq, -16).ok());
  Image short_pixels = sq;
  short_pixels.pixels.resize(10);
  EXPECT_EQ(MorphArm(short_pixels, 2).status().code(), absl::StatusCode::kInvalidArgument);
  Image two_channels(8, 8, 2);
  EXPECT_FALSE(MorphArm(two_channels, 2).ok());
  EXPECT_FALSE(MorphArm(Image(), 2).ok());
  Image zero_width = sq;
  zero_width.width = 0;
  EXPECT_FALSE(MorphArm(zero_width, 1).ok());
}

}  // namespace
}  // namespace vicx
