#include "core/image/segment.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace vicx {
namespace {

// A scene (a blue-green gradient wall and a brown table) and the same scene with a red arm.
struct Scene {
  Image empty, with_arm, arm_mask;  // arm_mask: 1 channel, 255 on the arm
};

Scene MakeScene() {
  const int w = 96, h = 80;
  cv::Mat bg(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x)
      bg.at<cv::Vec3b>(y, x) = cv::Vec3b(40, uint8_t(80 + x), uint8_t(150 + y));
  }
  cv::rectangle(bg, cv::Point(0, 55), cv::Point(w - 1, h - 1), cv::Scalar(120, 85, 50), -1);
  cv::Mat arm = bg.clone(), mask = cv::Mat::zeros(h, w, CV_8U);
  for (cv::Mat* m : {&arm, &mask}) {
    const cv::Scalar c = m == &arm ? cv::Scalar(160, 20, 20) : cv::Scalar(255);
    cv::line(*m, cv::Point(48, 78), cv::Point(30, 35), c, 7);
    cv::line(*m, cv::Point(30, 35), cv::Point(70, 20), c, 5);
  }
  auto to_image = [](const cv::Mat& m) {
    Image img(m.cols, m.rows, m.channels());
    for (int y = 0; y < m.rows; ++y)
      std::memcpy(img.row(y), m.ptr(y), size_t(m.cols) * m.channels());
    return img;
  };
  return {to_image(bg), to_image(arm), to_image(mask)};
}

// Intersection over union of the non-black pixels of `seg` and the true arm mask.
double Iou(const Image& seg, const Image& mask) {
  int inter = 0, uni = 0;
  for (int i = 0; i < seg.width * seg.height; ++i) {
    const bool a =
        seg.pixels[size_t(i) * 3] || seg.pixels[size_t(i) * 3 + 1] || seg.pixels[size_t(i) * 3 + 2];
    const bool b = mask.pixels[size_t(i)] != 0;
    inter += a && b;
    uni += a || b;
  }
  return uni ? double(inter) / uni : 1.0;
}

TEST(Segment, BackgroundDifferenceFindsTheArmAndKeepsItsColours) {
  const Scene s = MakeScene();
  auto seg = SegmentByBackground(s.with_arm, {s.empty, 30});
  ASSERT_TRUE(seg.ok()) << seg.status();
  EXPECT_GT(Iou(*seg, s.arm_mask), 0.95);
  // Robot pixels keep the frame's colour; the rest is black.
  size_t on_arm = 0;
  while (!s.arm_mask.pixels[on_arm] || !seg->pixels[on_arm * 3]) ++on_arm;
  EXPECT_EQ(seg->pixels[on_arm * 3], 160);
  EXPECT_EQ(seg->pixels[on_arm * 3 + 1], 20);
  EXPECT_EQ(seg->pixels[0], 0);
  // The empty scene has no robot.
  auto none = SegmentByBackground(s.empty, {s.empty, 30});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(Iou(*none, Image(s.empty.width, s.empty.height, 1)), 1.0);
}

TEST(Segment, ColourKeyFindsTheArmByHue) {
  const Scene s = MakeScene();
  ColorKeySegmentation key;
  key.colors = {{158, 18, 18}};
  auto seg = SegmentByColorKey(s.with_arm, key);
  ASSERT_TRUE(seg.ok()) << seg.status();
  EXPECT_GT(Iou(*seg, s.arm_mask), 0.95);
}

TEST(Segment, TheMasksAreWhatWasFoundEvenWhereTheArmIsBlack) {
  Scene s = MakeScene();
  // A black arm: on the black background of an arm-only frame it would be nothing.
  for (size_t i = 0; i < s.arm_mask.pixels.size(); ++i) {
    if (s.arm_mask.pixels[i]) std::fill_n(&s.with_arm.pixels[3 * i], 3, uint8_t(0));
  }
  auto mask = MaskByBackground(s.with_arm, {s.empty, 30});
  ASSERT_TRUE(mask.ok()) << mask.status();
  ASSERT_EQ(mask->channels, 1);
  int inter = 0, uni = 0;
  for (size_t i = 0; i < mask->pixels.size(); ++i) {
    inter += mask->pixels[i] && s.arm_mask.pixels[i];
    uni += mask->pixels[i] || s.arm_mask.pixels[i];
    EXPECT_TRUE(mask->pixels[i] == 0 || mask->pixels[i] == 255);
  }
  EXPECT_GT(double(inter) / uni, 0.95);
  auto cut = SegmentByBackground(s.with_arm, {s.empty, 30});
  ASSERT_TRUE(cut.ok());
  EXPECT_LT(Iou(*cut, s.arm_mask), 0.05);  // the arm-only frame lost it
  // The colour key's mask is the one its cut keeps.
  const Scene red = MakeScene();
  ColorKeySegmentation key;
  key.colors = {{158, 18, 18}};
  auto keyed = MaskByColorKey(red.with_arm, key);
  ASSERT_TRUE(keyed.ok());
  EXPECT_GT(Iou(*SegmentByColorKey(red.with_arm, key), *keyed), 0.99);
  EXPECT_FALSE(MaskByColorKey(red.with_arm, {}).ok());
}

TEST(Segment, BadInputsAreNamed) {
  const Scene s = MakeScene();
  Image small(10, 10, 3);
  EXPECT_NE(
      SegmentByBackground(s.with_arm, {small, 30}).status().message().find("background: is 10x10"),
      absl::string_view::npos);
  EXPECT_FALSE(SegmentByBackground(s.with_arm, {s.empty, 300}).ok());
  EXPECT_NE(SegmentByColorKey(s.with_arm, {}).status().message().find("colors"),
            absl::string_view::npos);
  EXPECT_FALSE(SegmentByColorKey(Image(), ColorKeySegmentation{{{1, 2, 3}}}).ok());
}

}  // namespace
}  // namespace vicx
