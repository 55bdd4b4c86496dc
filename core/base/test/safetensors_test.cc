#include "core/base/safetensors.h"

#include <gtest/gtest.h>

#include <cstring>

#include "core/base/file_util.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

std::vector<NamedTensor> SampleTensors() {
  return {
      {"b.weight", {2, 3}, {1, 2, 3, 4, 5, 6}},
      {"a.bias", {3}, {-1.5f, 0.25f, 1e-8f}},
      {"scalar", {}, {42}},
      {"empty", {0, 4}, {}},
  };
}

// Builds a file from a hand-written header and a data block, for malformed-input tests.
std::string RawFile(const std::string& header, const std::string& data, int64_t claimed_len = -1) {
  const uint64_t n = claimed_len >= 0 ? uint64_t(claimed_len) : header.size();
  std::string out;
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((n >> (8 * i)) & 0xFF));
  return out + header + data;
}

std::string Floats(int n) { return std::string(size_t(n) * 4, '\0'); }

::testing::AssertionResult RejectedWith(const absl::StatusOr<std::vector<NamedTensor>>& r,
                                        const std::string& needle) {
  if (r.ok()) return ::testing::AssertionFailure() << "accepted";
  if (std::string(r.status().message()).find(needle) == std::string::npos) {
    return ::testing::AssertionFailure() << "message lacks '" << needle << "': " << r.status();
  }
  return ::testing::AssertionSuccess();
}

TEST(Safetensors, RoundTrip) {
  const std::string dir = testing::ScratchDir();
  const std::string path = JoinPath(dir, "t.safetensors");
  const std::map<std::string, std::string> meta = {{"format", "pt"}, {"note", "hello \"x\""}};
  ASSERT_TRUE(WriteSafetensors(path, SampleTensors(), meta).ok());

  auto bytes = ReadFile(path);
  ASSERT_TRUE(bytes.ok());
  uint64_t n = 0;
  std::memcpy(&n, bytes->data(), 8);
  EXPECT_EQ(n % 8, 0u) << "header must be padded to a multiple of 8";
  EXPECT_EQ(bytes->size(), 8 + n + (6 + 3 + 1) * 4);

  auto t = ReadSafetensors(path);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 4u);
  // Name order, whatever order they were given in.
  EXPECT_EQ((*t)[0].name, "a.bias");
  EXPECT_EQ((*t)[1].name, "b.weight");
  EXPECT_EQ((*t)[2].name, "empty");
  EXPECT_EQ((*t)[3].name, "scalar");
  EXPECT_EQ((*t)[0].data, (std::vector<float>{-1.5f, 0.25f, 1e-8f}));
  EXPECT_EQ((*t)[1].shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ((*t)[1].data, (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ((*t)[2].shape, (std::vector<int64_t>{0, 4}));
  EXPECT_TRUE((*t)[2].data.empty());
  EXPECT_TRUE((*t)[3].shape.empty());
  EXPECT_EQ((*t)[3].data, std::vector<float>{42});

  auto m = ReadSafetensorsMetadata(path);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(*m, meta);
}

TEST(Safetensors, NoMetadataAndNoTensors) {
  const std::string path = JoinPath(testing::ScratchDir(), "e.safetensors");
  ASSERT_TRUE(WriteSafetensors(path, {}, {}).ok());
  auto t = ReadSafetensors(path);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_TRUE(t->empty());
  auto m = ReadSafetensorsMetadata(path);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_TRUE(m->empty());
}

TEST(Safetensors, WriterRejectsBadTensors) {
  const std::string path = JoinPath(testing::ScratchDir(), "bad.safetensors");
  auto st = WriteSafetensors(path, {{"x", {2, 2}, {1, 2, 3}}}, {});
  EXPECT_FALSE(st.ok());
  EXPECT_NE(std::string(st.message()).find("'x'"), std::string::npos) << st;
  st = WriteSafetensors(path, {{"x", {1}, {1}}, {"x", {1}, {2}}}, {});
  EXPECT_FALSE(st.ok());
  EXPECT_NE(std::string(st.message()).find("twice"), std::string::npos) << st;
  EXPECT_FALSE(WriteSafetensors(path, {{"", {1}, {1}}}, {}).ok());
  EXPECT_FALSE(WriteSafetensors(path, {{"__metadata__", {1}, {1}}}, {}).ok());
  EXPECT_FALSE(WriteSafetensors(path, {{"neg", {-1}, {}}}, {}).ok());
  EXPECT_FALSE(PathExists(path));
}

TEST(Safetensors, RejectsTruncatedFiles) {
  auto good = EncodeSafetensors(SampleTensors(), {{"k", "v"}});
  ASSERT_TRUE(good.ok());
  ASSERT_TRUE(DecodeSafetensors(*good, "good").ok());
  // Every proper prefix must be refused (and never crash).
  for (size_t len = 0; len < good->size(); ++len) {
    EXPECT_FALSE(DecodeSafetensors(good->substr(0, len), "cut").ok()) << "prefix " << len;
  }
  EXPECT_TRUE(RejectedWith(DecodeSafetensors(good->substr(0, 4), "cut"), "shorter than"));
  EXPECT_TRUE(RejectedWith(DecodeSafetensors(good->substr(0, 20), "cut"), "past the end"));
  EXPECT_TRUE(RejectedWith(DecodeSafetensors(good->substr(0, good->size() - 4), "cut"), "outside"));

  // On disk as well, for the header-only reader.
  const std::string path = JoinPath(testing::ScratchDir(), "cut.safetensors");
  ASSERT_TRUE(WriteFileAtomic(path, good->substr(0, 30)).ok());
  EXPECT_FALSE(ReadSafetensors(path).ok());
  EXPECT_FALSE(ReadSafetensorsMetadata(path).ok());
}

TEST(Safetensors, RejectsBadHeaderLength) {
  const std::string header = R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})";
  EXPECT_TRUE(DecodeSafetensors(RawFile(header, Floats(1)), "ok").ok());
  EXPECT_TRUE(
      RejectedWith(DecodeSafetensors(RawFile(header, Floats(1), 1000), "f"), "past the end"));
  EXPECT_TRUE(
      RejectedWith(DecodeSafetensors(RawFile(header, Floats(1), int64_t(1) << 40), "f"), "cap"));
  // A header length that cuts the JSON short.
  EXPECT_TRUE(RejectedWith(DecodeSafetensors(RawFile(header, Floats(1), 10), "f"), "JSON"));
  // Length 0xFFFF... (would overflow 8 + n).
  EXPECT_FALSE(DecodeSafetensors(RawFile(header, "", int64_t(-1) & INT64_MAX), "f").ok());
  std::string huge = RawFile(header, Floats(1));
  std::memset(huge.data(), 0xFF, 8);
  EXPECT_FALSE(DecodeSafetensors(huge, "f").ok());
}

TEST(Safetensors, RejectsMalformedHeaders) {
  auto dec = [](const std::string& header, int floats) {
    return DecodeSafetensors(RawFile(header, Floats(floats)), "f");
  };
  EXPECT_TRUE(RejectedWith(dec("not json", 0), "JSON"));
  EXPECT_TRUE(RejectedWith(dec("[1,2]", 0), "JSON"));
  EXPECT_TRUE(RejectedWith(dec(R"({"x":{"dtype":"F16","shape":[2],"data_offsets":[0,4]}})", 1),
                           "'x' has dtype 'F16'"));
  EXPECT_TRUE(RejectedWith(dec(R"({"x":{"shape":[1],"data_offsets":[0,4]}})", 1), "'x'"));
  EXPECT_TRUE(RejectedWith(dec(R"({"x":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 2),
                           "tensor 'x': shape [3] needs 3 floats"));
  EXPECT_TRUE(
      RejectedWith(dec(R"({"x":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", 1), "'x'"));
  EXPECT_TRUE(
      RejectedWith(dec(R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[4,0]}})", 1), "'x'"));
  EXPECT_TRUE(RejectedWith(dec(R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[0]}})", 1),
                           "'x' needs 'data_offsets'"));
  EXPECT_TRUE(RejectedWith(dec(R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", 2),
                           "cover 4 bytes of the 8"));
  EXPECT_TRUE(RejectedWith(dec(R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", 2),
                           "gap of 4 bytes before tensor 'x'"));
  EXPECT_TRUE(RejectedWith(
      dec(R"({"x":{"dtype":"F32","shape":[4294967296,4294967296,16],"data_offsets":[0,4]}})", 1),
      "'x'"));
  EXPECT_TRUE(RejectedWith(dec(R"({"__metadata__":{"k":1}})", 0), "'k'"));
  EXPECT_TRUE(RejectedWith(dec(R"({"__metadata__":[]})", 0), "__metadata__"));
}

TEST(Safetensors, RejectsOverlappingOffsets) {
  const std::string header = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                             R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})";
  auto r = DecodeSafetensors(RawFile(header, Floats(3)), "f");
  EXPECT_TRUE(RejectedWith(r, "tensor 'b' overlaps tensor 'a'"));
  // Two tensors sharing one range.
  const std::string same = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                           R"("b":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  EXPECT_TRUE(RejectedWith(DecodeSafetensors(RawFile(same, Floats(2)), "f"), "overlaps"));
}

TEST(Safetensors, ErrorsNameTheFile) {
  const std::string path = JoinPath(testing::ScratchDir(), "named.safetensors");
  ASSERT_TRUE(WriteFileAtomic(path, RawFile("{}", "", 99)).ok());
  auto r = ReadSafetensors(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.status().message()).find(path), std::string::npos) << r.status();
  EXPECT_FALSE(ReadSafetensors(path + ".missing").ok());
  EXPECT_FALSE(ReadSafetensorsMetadata(path + ".missing").ok());
}

}  // namespace
}  // namespace vicx
