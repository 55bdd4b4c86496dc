#include "proto/frame_codec.h"

#include <gtest/gtest.h>

#include "server/test/tiny_bundle.h"

namespace vicx {
namespace {

namespace pb = vicx::v1;
using server::testing::TinyArmFrame;

google::protobuf::RepeatedPtrField<pb::Frame> Frames(std::vector<pb::Frame> v) {
  google::protobuf::RepeatedPtrField<pb::Frame> out;
  for (auto& f : v) *out.Add() = std::move(f);
  return out;
}

pb::Frame Png(const Image& img) { return *EncodeFrame(img, pb::IMAGE_ENCODING_PNG); }
pb::Frame Raw(const Image& img) { return *EncodeFrame(img, pb::IMAGE_ENCODING_RAW_RGB8); }

void ExpectInvalid(const absl::StatusOr<std::vector<Image>>& r, const std::string& needle) {
  ASSERT_FALSE(r.ok()) << "expected an error containing '" << needle << "'";
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
  EXPECT_NE(std::string(r.status().message()).find(needle), std::string::npos) << r.status();
}

TEST(FrameDecoder, PngAndRawDecodeToTheSameImage) {
  const Image img = TinyArmFrame(1, 5, 30);
  FrameLimits lim;
  auto a = DecodeFrames(Frames({Png(img), Raw(img)}), lim);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_EQ(a->size(), 2u);
  EXPECT_EQ((*a)[0].pixels, img.pixels);
  EXPECT_EQ((*a)[1].pixels, img.pixels);
}

TEST(FrameDecoder, EveryMalformedFrameIsNamed) {
  const Image img = TinyArmFrame(0, 0, 30);
  FrameLimits lim;
  lim.max_frames = 3;
  lim.max_side = 64;
  ExpectInvalid(DecodeFrames(Frames({}), lim), "frames: the video has no frames");
  ExpectInvalid(DecodeFrames(Frames({Png(img), Png(img), Png(img), Png(img)}), lim), "at most 3");

  pb::Frame empty = Png(img);
  empty.clear_data();
  ExpectInvalid(DecodeFrames(Frames({Png(img), empty}), lim), "frames[1].data: empty");

  pb::Frame unspecified = Png(img);
  unspecified.set_encoding(pb::IMAGE_ENCODING_UNSPECIFIED);
  ExpectInvalid(DecodeFrames(Frames({unspecified}), lim), "frames[0].encoding: unspecified");

  pb::Frame unknown = Png(img);
  unknown.set_encoding(static_cast<pb::ImageEncoding>(99));
  ExpectInvalid(DecodeFrames(Frames({unknown}), lim), "frames[0].encoding: unknown value 99");

  pb::Frame png_says_jpeg = Png(img);
  png_says_jpeg.set_encoding(pb::IMAGE_ENCODING_JPEG);
  ExpectInvalid(DecodeFrames(Frames({png_says_jpeg}), lim), "frames[0].data: not a JPEG");

  pb::Frame truncated = Png(img);
  truncated.set_data(truncated.data().substr(0, 40));
  ExpectInvalid(DecodeFrames(Frames({Png(img), truncated}), lim), "frames[1].data");

  pb::Frame junk = Png(img);
  junk.set_data(std::string("\x89PNG\r\n\x1a\n", 8) + std::string(500, 'x'));
  ExpectInvalid(DecodeFrames(Frames({junk}), lim), "frames[0].data");

  pb::Frame raw_short = Raw(img);
  raw_short.mutable_data()->pop_back();
  ExpectInvalid(DecodeFrames(Frames({Raw(img), Raw(img), raw_short}), lim), "frames[2].data");

  pb::Frame raw_no_size = Raw(img);
  raw_no_size.set_width(0);
  ExpectInvalid(DecodeFrames(Frames({raw_no_size}), lim), "width and height are required");

  pb::Frame wrong_size = Png(img);
  wrong_size.set_width(32);
  ExpectInvalid(DecodeFrames(Frames({wrong_size}), lim), "width/height say 32x64");

  const Image other = TinyArmFrame(0, 0, 30, 48);
  ExpectInvalid(DecodeFrames(Frames({Png(img), Png(other)}), lim),
                "frames[1]: is 48x48 but frames[0] is 64x64");

  lim.max_side = 32;
  ExpectInvalid(DecodeFrames(Frames({Png(img)}), lim), "larger than the server's limit of 32");
  ExpectInvalid(DecodeFrames(Frames({Raw(img)}), lim), "larger than the server's limit of 32");
}

}  // namespace
}  // namespace vicx
