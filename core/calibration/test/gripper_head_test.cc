// The gripper head's geometry on drawn frames: projection, fingertip alignment, reading, and its
// validation. (client/model/test fits it on real rendered frames.)
#include "core/calibration/gripper_head.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/image/camera.h"

namespace vicx::calib {
namespace {

// u = 100 x + 50, v = 100 y + 50: the hand at (0.1, 0.1, z) is pixel (60, 60) of 120 x 120.
CameraMatrix Affine() { return {100, 0, 0, 50, 0, 100, 0, 50, 0, 0, 0, 1}; }

GripperHead Head() {
  GripperHead h;
  h.enabled = true;
  h.image_width = h.image_height = 120;
  h.camera = Affine();
  h.weights.assign(size_t(h.crop_width) * h.crop_height, 0.0f);
  return h;
}

void Fill(Image* img, int x0, int x1, int y0, int y1, int scale = 1) {
  for (int y = y0 * scale; y < (y1 + 1) * scale; ++y) {
    for (int x = x0 * scale; x < (x1 + 1) * scale; ++x) {
      uint8_t* p = img->row(y) + size_t(x) * 3;
      p[0] = 180;
      p[1] = 30;
      p[2] = 30;
    }
  }
}

// A palm above the hand point and fingers hanging to row 80: together (closed) or two prongs
// with a gap around column 60 (open).
Image Gripper(bool open, int scale = 1) {
  Image img(120 * scale, 120 * scale, 3);
  Fill(&img, 52, 67, 56, 62, scale);
  if (open) {
    Fill(&img, 52, 54, 63, 80, scale);
    Fill(&img, 65, 67, 63, 80, scale);
  } else {
    Fill(&img, 56, 63, 63, 80, scale);
  }
  return img;
}

TEST(Camera, ProjectsThroughTheMatrixAndNotBehindIt) {
  const auto uv = ProjectPoint(Affine(), {0.1, -0.2, 7.0});
  EXPECT_DOUBLE_EQ(uv[0], 60.0);
  EXPECT_DOUBLE_EQ(uv[1], 30.0);
  // A pinhole looking along +z: w = z, so points at or behind z = 0 have no image.
  const CameraMatrix pin = {10, 0, 5, 0, 0, 10, 5, 0, 0, 0, 1, 0};
  const auto p = ProjectPoint(pin, {1, 2, 2});
  EXPECT_DOUBLE_EQ(p[0], 10.0);
  EXPECT_DOUBLE_EQ(p[1], 15.0);
  EXPECT_TRUE(std::isnan(ProjectPoint(pin, {1, 2, 0})[0]));
  EXPECT_TRUE(std::isnan(ProjectPoint(pin, {1, 2, -1})[1]));
}

TEST(Camera, CentreIsThePointTheMatrixMapsToZero) {
  // K [I | -C] for C = (1, 2, 3), K = [10 0 5; 0 10 5; 0 0 1].
  const CameraMatrix P = {10, 0, 5, -25, 0, 10, 5, -35, 0, 0, 1, -3};
  const auto c = CameraCentre(P);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR((*c)[0], 1.0, 1e-12);
  EXPECT_NEAR((*c)[1], 2.0, 1e-12);
  EXPECT_NEAR((*c)[2], 3.0, 1e-12);
  EXPECT_FALSE(CameraCentre(Affine()).has_value());  // parallel projection: no centre
}

TEST(GripperHead, CropEndsAtTheFingertipsAndIsCentredOnThem) {
  const GripperHead h = Head();
  for (bool open : {false, true}) {
    const auto crop = GripperCrop(h, Gripper(open), {0.1, 0.1, 0.3});
    ASSERT_TRUE(crop.has_value());
    ASSERT_EQ(crop->size(), 400u);
    // Crop rows 61..80, columns 50..69 (the fingers' centre column 59.5 rounds to 60).
    auto at = [&](int x, int y) { return (*crop)[size_t(y - 61) * 20 + size_t(x - 50)]; };
    EXPECT_EQ(at(60, 80), open ? 0.0f : 1.0f) << "open " << open;  // between the prongs or not
    EXPECT_EQ(at(53, 80), open ? 1.0f : 0.0f) << "open " << open;  // the left prong
    EXPECT_EQ(at(60, 61), 1.0f);                                   // the palm
    EXPECT_EQ(at(50, 70), 0.0f);
  }
}

TEST(GripperHead, FingertipsAreTheLowestArmRowAndTheFingersCentreColumn) {
  const GripperHead h = Head();
  for (bool open : {false, true}) {
    const auto tips = FindFingertips(h, Gripper(open), {0.1, 0.1, 0.3});
    ASSERT_TRUE(tips.has_value());
    EXPECT_DOUBLE_EQ((*tips)[0], 59.5) << "open " << open;  // both fingers, or the two prongs
    EXPECT_DOUBLE_EQ((*tips)[1], 80.0) << "open " << open;
  }
  // A frame twice the size is read in the head's pixels.
  const auto large = FindFingertips(h, Gripper(false, 2), {0.1, 0.1, 0.3});
  ASSERT_TRUE(large.has_value());
  EXPECT_DOUBLE_EQ((*large)[1], 80.0);
  EXPECT_FALSE(FindFingertips(h, Gripper(false), {10.0, 0.1, 0.3}));  // projects off the frame
  EXPECT_FALSE(FindFingertips(h, Image(), {0.1, 0.1, 0.3}));
}

TEST(GripperHead, ReadsTheOpeningThroughItsWeightsClamped) {
  GripperHead h = Head();
  // Arm in the centre column of the crop means closed: 20 such pixels take 1 down to 0.
  for (int r = 0; r < 20; ++r) h.weights[size_t(r) * 20 + 10] = -0.05f;
  h.bias = 1.0;
  const auto closed = ReadGripperOpening(h, Gripper(false), {0.1, 0.1, 0.3});
  const auto open = ReadGripperOpening(h, Gripper(true), {0.1, 0.1, 0.3});
  ASSERT_TRUE(closed && open);
  EXPECT_NEAR(*closed, 0.0, 1e-6);
  EXPECT_NEAR(*open, 1.0 - 0.05 * 2, 1e-6);  // only the palm's rows 61 and 62: the gap below
  h.bias = 5.0;
  EXPECT_EQ(*ReadGripperOpening(h, Gripper(true), {0.1, 0.1, 0.3}), 1.0);
  h.bias = -5.0;
  EXPECT_EQ(*ReadGripperOpening(h, Gripper(true), {0.1, 0.1, 0.3}), 0.0);
}

TEST(GripperHead, FramesOfAnotherSizeAreSampledToTheHeadsSize) {
  const GripperHead h = Head();
  for (bool open : {false, true}) {
    const auto small = GripperCrop(h, Gripper(open, 1), {0.1, 0.1, 0.3});
    const auto large = GripperCrop(h, Gripper(open, 2), {0.1, 0.1, 0.3});
    ASSERT_TRUE(small && large);
    EXPECT_EQ(*small, *large) << "open " << open;
  }
}

TEST(GripperHead, NoReadingWithoutAHandNearTheProjection) {
  const GripperHead h = Head();
  EXPECT_FALSE(GripperCrop(h, Gripper(false), {10.0, 0.1, 0.3}));   // projects off the frame
  EXPECT_FALSE(GripperCrop(h, Gripper(false), {-0.4, -0.4, 0.3}));  // arm far from (10, 10)
  EXPECT_FALSE(GripperCrop(h, Image(), {0.1, 0.1, 0.3}));           // no frame
  // One stray pixel below the fingers is noise, not the fingertips.
  Image noisy = Gripper(false);
  Fill(&noisy, 60, 60, 100, 100);
  EXPECT_EQ(*GripperCrop(h, noisy, {0.1, 0.1, 0.3}),
            *GripperCrop(h, Gripper(false), {0.1, 0.1, 0.3}));
  // A head built in memory whose weights do not fit its crop reads nothing (never past them).
  GripperHead short_weights = h;
  short_weights.weights.resize(10);
  EXPECT_FALSE(ReadGripperOpening(short_weights, Gripper(false), {0.1, 0.1, 0.3}));
  // Dim pixels (at or under the threshold) are background.
  Image dim(120, 120, 3);
  for (uint8_t& p : dim.pixels) p = uint8_t(h.foreground_threshold);
  EXPECT_FALSE(GripperCrop(h, dim, {0.1, 0.1, 0.3}));
}

TEST(GripperHead, ValidationNamesTheField) {
  EXPECT_TRUE(ValidateGripperHead(GripperHead{}).ok());  // disabled: nothing to check
  EXPECT_TRUE(ValidateGripperHead(Head()).ok());
  struct Case {
    void (*mutate)(GripperHead*);
    const char* needle;
  };
  for (const Case& c : std::vector<Case>{
           {[](GripperHead* h) { h->image_width = 0; }, "image size"},
           {[](GripperHead* h) { h->camera[3] = std::nan(""); }, "camera"},
           {[](GripperHead* h) { h->crop_width = 0; }, "crop_width"},
           {[](GripperHead* h) { h->search_below = 1000; }, "search_below"},
           {[](GripperHead* h) { h->search_above = -1; }, "search_above"},
           {[](GripperHead* h) { h->foreground_threshold = 255; }, "foreground_threshold"},
           {[](GripperHead* h) { h->weights.pop_back(); }, "weights has 399 values"},
           {[](GripperHead* h) { h->weights[7] = INFINITY; }, "non-finite"},
           {[](GripperHead* h) { h->bias = NAN; }, "bias"},
       }) {
    GripperHead h = Head();
    c.mutate(&h);
    const absl::Status st = ValidateGripperHead(h);
    EXPECT_FALSE(st.ok()) << c.needle;
    EXPECT_NE(st.message().find(c.needle), std::string::npos) << st.message();
  }
}

}  // namespace
}  // namespace vicx::calib
