#include "sim/snapshot_codec.h"

#include <gtest/gtest.h>

#include <cstring>

#include "sim/test/test_env.h"

namespace vicx::sim {
namespace {

TEST(SnapshotCodec, RoundTripContinuesBitIdentically) {
  auto env = MakeEnv("drawer-open");
  env->Reset(5);
  for (int i = 0; i < 25; ++i) env->Step(env->ExpertAction());
  const std::string bytes = EncodeSnapshot(env->Save());
  std::vector<double> expected;
  for (int i = 0; i < 20; ++i) env->Step(env->ExpertAction());
  expected.assign(env->data()->qpos, env->data()->qpos + env->model()->nq);

  auto decoded = DecodeSnapshot(bytes);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  auto other = MakeEnv("drawer-open");
  other->Reset(77);
  ASSERT_TRUE(other->Restore(*decoded).ok());
  EXPECT_EQ(other->step(), 25);
  for (int i = 0; i < 20; ++i) other->Step(other->ExpertAction());
  EXPECT_EQ(std::memcmp(other->data()->qpos, expected.data(), expected.size() * sizeof(double)), 0);
}

TEST(SnapshotCodec, MalformedBytesAreRefused) {
  auto env = MakeEnv("reach");
  env->Reset(1);
  const std::string good = EncodeSnapshot(env->Save());
  EXPECT_FALSE(DecodeSnapshot("").ok());
  EXPECT_FALSE(DecodeSnapshot("nonsense bytes").ok());
  // Every truncation, and trailing garbage.
  for (size_t n = 0; n < good.size(); n += 7) {
    EXPECT_FALSE(DecodeSnapshot(good.substr(0, n)).ok()) << n;
  }
  EXPECT_FALSE(DecodeSnapshot(good + "x").ok());
  std::string bad_version = good;
  bad_version[4] = 9;
  auto st = DecodeSnapshot(bad_version).status();
  EXPECT_NE(st.message().find("version"), absl::string_view::npos) << st;
  // A huge array count is refused, not allocated.
  std::string huge = good;
  const uint32_t n = 0xFFFFFFFFu;
  std::memcpy(&huge[4 + 4 + 8 + 4 + 8 + 1 + 4], &n, 4);
  EXPECT_FALSE(DecodeSnapshot(huge).ok());
}

}  // namespace
}  // namespace vicx::sim
