#include "core/base/npy.h"

#include <gtest/gtest.h>

namespace vicx {
namespace {

TEST(Npy, RoundTripFloat32) {
  const std::vector<float> v = {1.5f, -2.0f, 3.25f, 0.0f, 7.0f, 8.0f};
  const std::string bytes = NpyEncode(NpyFromFloats(v, {3, 2}));
  // numpy's format: magic, version 1.0, header padded so data starts at a multiple of 64.
  ASSERT_EQ(bytes.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  EXPECT_EQ((bytes.size() - v.size() * 4) % 64, 0u);
  EXPECT_NE(bytes.find("'shape': (3, 2)"), std::string::npos);
  auto a = NpyDecode(bytes);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->shape, (std::vector<int64_t>{3, 2}));
  EXPECT_EQ(*NpyToFloats(*a), v);
}

TEST(Npy, OneDimensionalShapeHasTrailingComma) {
  const std::string bytes = NpyEncode(NpyFromFloats({1, 2, 3}, {3}));
  EXPECT_NE(bytes.find("'shape': (3,)"), std::string::npos);
  EXPECT_EQ(NpyDecode(bytes)->shape, std::vector<int64_t>{3});
}

TEST(Npy, RejectsMalformed) {
  const std::string good = NpyEncode(NpyFromFloats({1, 2, 3, 4}, {2, 2}));
  EXPECT_FALSE(NpyDecode("").ok());
  EXPECT_FALSE(NpyDecode("not numpy at all").ok());
  EXPECT_FALSE(NpyDecode(good.substr(0, good.size() - 1)).ok());  // truncated data
  EXPECT_FALSE(NpyDecode(good.substr(0, 20)).ok());               // truncated header
  std::string bad_dtype = good;
  bad_dtype.replace(bad_dtype.find("<f4"), 3, "<c8");
  EXPECT_FALSE(NpyDecode(bad_dtype).ok());
  std::string fortran = good;
  fortran.replace(fortran.find("False"), 5, "True ");
  EXPECT_FALSE(NpyDecode(fortran).ok());
}

TEST(Npy, ToFloatsRejectsOtherDtypes) {
  NpyArray a;
  a.dtype = "<i4";
  a.shape = {1};
  a.data = std::string(4, '\0');
  EXPECT_FALSE(NpyToFloats(a).ok());
}

}  // namespace
}  // namespace vicx
