#include "core/data/dataset.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/base/file_util.h"
#include "core/base/npy.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

EpisodeMeta Meta(const std::string& task, uint64_t seed) {
  EpisodeMeta m;
  m.id = EpisodeId(task, "canonical", seed);
  m.task = task;
  m.embodiment = "canonical";
  m.seed = seed;
  m.camera = "corner4";
  m.width = 16;
  m.height = 12;
  return m;
}

Image Frame(int w, int h, uint8_t v) {
  Image img(w, h, 3);
  for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = uint8_t(v + i % 13);
  return img;
}

void WriteEpisode(const std::string& dir, const std::string& task, uint64_t seed, int frames) {
  auto w = EpisodeWriter::Begin(dir, Meta(task, seed));
  ASSERT_TRUE(w.ok()) << w.status();
  for (int i = 0; i < frames; ++i) {
    ASSERT_TRUE(
        w->AddFrame(Frame(16, 12, uint8_t(i)), nullptr, nullptr, {0.1f * i, 0.6f, 0.2f, 1.0f})
            .ok());
  }
  ASSERT_TRUE(w->Commit(true, frames - 1).ok());
}

TEST(Dataset, RoundTrip) {
  const std::string dir = testing::ScratchDir();
  WriteEpisode(dir, "reach", 0, 3);
  WriteEpisode(dir, "reach", 1, 5);
  WriteEpisode(dir, "basketball", 7, 2);
  auto written =
      WriteManifest(dir, R"({"note":"test"})",
                    {EpisodeId("reach", "canonical", 0), EpisodeId("reach", "canonical", 1),
                     EpisodeId("basketball", "canonical", 7)});
  ASSERT_TRUE(written.ok()) << written.status();
  auto man = ReadManifest(dir);
  ASSERT_TRUE(man.ok()) << man.status();
  EXPECT_EQ(man->episodes.size(), 3u);
  EXPECT_EQ(man->total_frames, 10);
  EXPECT_EQ(man->frames_per_task.at("reach"), 8);
  EXPECT_EQ(man->width, 16);
  auto ep = ReadEpisode(JoinPath(JoinPath(dir, "episodes"), EpisodeId("reach", "canonical", 1)),
                        Verify::kChecksums);
  ASSERT_TRUE(ep.ok()) << ep.status();
  ASSERT_EQ(ep->states.size(), 5u);
  EXPECT_FLOAT_EQ(ep->states[4][0], 0.4f);
  EXPECT_TRUE(ep->meta.success);
  auto img = ReadPng(ep->ArmFramePath(2));
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img->pixels, Frame(16, 12, 2).pixels);
}

// A mask whose robot pixels are those of row `r` and below.
Image MaskFrom(int w, int h, int r) {
  Image m(w, h, 1);
  for (int y = r; y < h; ++y) {
    for (int x = 0; x < w; ++x) m.pixels[size_t(y) * w + x] = 255;
  }
  return m;
}

TEST(Dataset, MasksTravelWithTheirFrames) {
  const std::string dir = testing::ScratchDir();
  EpisodeMeta meta = Meta("reach", 4);
  meta.has_mask = true;
  auto w = EpisodeWriter::Begin(dir, meta);
  ASSERT_TRUE(w.ok()) << w.status();
  const Image arm = Frame(16, 12, 0);
  // Refused: a frame without its mask, a mask of three channels or another size.
  EXPECT_NE(w->AddFrame(arm, nullptr, nullptr, {0, 0, 0, 0}).message().find("masks"),
            absl::string_view::npos);
  EXPECT_FALSE(w->AddFrame(arm, nullptr, &arm, {0, 0, 0, 0}).ok());
  const Image small = MaskFrom(8, 8, 0);
  EXPECT_NE(w->AddFrame(arm, nullptr, &small, {0, 0, 0, 0}).message().find("mask 0"),
            absl::string_view::npos);
  for (int i = 0; i < 3; ++i) {
    const Image m = MaskFrom(16, 12, 4 * i);
    ASSERT_TRUE(w->AddFrame(arm, nullptr, &m, {0, 0, 0, 0}).ok());
  }
  ASSERT_TRUE(w->Commit(true, 2).ok());
  const std::string ep_dir = JoinPath(JoinPath(dir, "episodes"), meta.id);
  auto ep = ReadEpisode(ep_dir, Verify::kChecksums);
  ASSERT_TRUE(ep.ok()) << ep.status();
  EXPECT_TRUE(ep->meta.has_mask);
  auto m1 = ReadPng(ep->MaskFramePath(1));
  ASSERT_TRUE(m1.ok()) << m1.status();
  EXPECT_EQ(m1->channels, 1);
  EXPECT_EQ(m1->pixels, MaskFrom(16, 12, 4).pixels);
  // A model whose encoder reads masks is fed them; any other, the arm-only frame.
  EXPECT_EQ(ReadModelFrame(*ep, 1, true)->pixels, m1->pixels);
  EXPECT_EQ(ReadModelFrame(*ep, 1, false)->pixels, arm.pixels);
  // A missing mask file is data loss, named.
  ASSERT_TRUE(RemoveAll(ep->MaskFramePath(2)).ok());
  EXPECT_NE(ReadEpisode(ep_dir).status().message().find("mask/000002.png"),
            absl::string_view::npos);
}

TEST(Dataset, EpisodesFromBeforeMasksReadWithout) {
  const std::string dir = testing::ScratchDir();
  WriteEpisode(dir, "reach", 0, 2);
  const std::string ep_dir =
      JoinPath(JoinPath(dir, "episodes"), EpisodeId("reach", "canonical", 0));
  const std::string path = JoinPath(ep_dir, "episode.json");
  nlohmann::json j = nlohmann::json::parse(*ReadFile(path));
  j.erase("has_mask");
  ASSERT_TRUE(WriteFileAtomic(path, j.dump()).ok());
  auto ep = ReadEpisode(ep_dir);
  ASSERT_TRUE(ep.ok()) << ep.status();
  EXPECT_FALSE(ep->meta.has_mask);
  EXPECT_EQ(ReadModelFrame(*ep, 1, true)->pixels, Frame(16, 12, 1).pixels);  // no mask to feed
  j["has_mask"] = "yes";
  ASSERT_TRUE(WriteFileAtomic(path, j.dump()).ok());
  EXPECT_NE(ReadEpisode(ep_dir).status().message().find("has_mask"), absl::string_view::npos);
}

TEST(Dataset, UncommittedEpisodeLeavesNothing) {
  const std::string dir = testing::ScratchDir();
  {
    auto w = EpisodeWriter::Begin(dir, Meta("reach", 3));
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE(w->AddFrame(Frame(16, 12, 0), nullptr, nullptr, {0, 0, 0, 0}).ok());
  }  // destroyed without Commit
  EXPECT_TRUE(ListDir(JoinPath(dir, "episodes"))->empty());
}

TEST(Dataset, WrongFrameSizeIsRejected) {
  const std::string dir = testing::ScratchDir();
  auto w = EpisodeWriter::Begin(dir, Meta("reach", 0));
  ASSERT_TRUE(w.ok());
  absl::Status st = w->AddFrame(Frame(8, 8, 0), nullptr, nullptr, {0, 0, 0, 0});
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("16x12"), absl::string_view::npos);
}

TEST(Dataset, CommittedEpisodeCannotBeOverwritten) {
  const std::string dir = testing::ScratchDir();
  WriteEpisode(dir, "reach", 0, 2);
  EXPECT_EQ(EpisodeWriter::Begin(dir, Meta("reach", 0)).status().code(),
            absl::StatusCode::kAlreadyExists);
}

class CorruptManifest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::ScratchDir();
    WriteEpisode(dir_, "reach", 0, 3);
    ASSERT_TRUE(WriteManifest(dir_, "{}", {EpisodeId("reach", "canonical", 0)}).ok());
    manifest_ = JoinPath(dir_, "manifest.json");
    doc_ = nlohmann::json::parse(*ReadFile(manifest_));
  }
  std::string Error() {
    auto m = ReadManifest(dir_);
    EXPECT_FALSE(m.ok());
    return std::string(m.status().message());
  }
  void Write(const nlohmann::json& j) { ASSERT_TRUE(WriteFileAtomic(manifest_, j.dump()).ok()); }
  std::string dir_, manifest_;
  nlohmann::json doc_;
};

TEST_F(CorruptManifest, NotJson) {
  ASSERT_TRUE(WriteFileAtomic(manifest_, "{\"format\": \"vicx-dataset\", ").ok());
  EXPECT_NE(Error().find("not valid JSON"), std::string::npos);
}

TEST_F(CorruptManifest, MissingManifest) {
  ASSERT_TRUE(RemoveAll(manifest_).ok());
  EXPECT_EQ(ReadManifest(dir_).status().code(), absl::StatusCode::kNotFound);
}

TEST_F(CorruptManifest, WrongFormat) {
  doc_["format"] = "something-else";
  Write(doc_);
  EXPECT_NE(Error().find("field 'format'"), std::string::npos);
}

TEST_F(CorruptManifest, WrongFieldType) {
  doc_["width"] = "wide";
  Write(doc_);
  EXPECT_NE(Error().find("field 'width' has the wrong type"), std::string::npos);
}

TEST_F(CorruptManifest, CountsDoNotAddUp) {
  doc_["num_frames"] = 99;
  Write(doc_);
  EXPECT_NE(Error().find("'num_frames' is 99"), std::string::npos);
}

TEST_F(CorruptManifest, EpisodeJsonEditedAfterTheFact) {
  const std::string ep_json = JoinPath(
      JoinPath(JoinPath(dir_, "episodes"), EpisodeId("reach", "canonical", 0)), "episode.json");
  std::string text = *ReadFile(ep_json);
  text.insert(text.size() - 1, " ");
  ASSERT_TRUE(WriteFileAtomic(ep_json, text).ok());
  EXPECT_NE(Error().find("does not match its sha256"), std::string::npos);
}

TEST_F(CorruptManifest, EpisodeIdThatLeavesTheDataset) {
  doc_["episodes"][0]["id"] = "../../etc";
  Write(doc_);
  EXPECT_NE(Error().find("bad episode id"), std::string::npos);
}

TEST_F(CorruptManifest, VerifyCrossChecksEpisodesAgainstTheManifest) {
  EXPECT_TRUE(VerifyDataset(dir_, Verify::kChecksums).ok());
  doc_["episodes"][0]["success"] = false;
  Write(doc_);
  auto v = VerifyDataset(dir_, Verify::kSizes);
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.status().message().find("disagrees with manifest.json"), absl::string_view::npos);
}

TEST_F(CorruptManifest, CountsPerTaskDoNotAddUp) {
  doc_["counts"]["reach"]["frames"] = 2;
  Write(doc_);
  EXPECT_NE(Error().find("counts[reach]"), std::string::npos);
}

TEST_F(CorruptManifest, DuplicateEpisode) {
  doc_["episodes"].push_back(doc_["episodes"][0]);
  doc_["num_episodes"] = 2;
  doc_["num_frames"] = 6;
  Write(doc_);
  EXPECT_NE(Error().find("listed twice"), std::string::npos);
}

TEST_F(CorruptManifest, FloatAndOutOfRangeIntegers) {
  doc_["width"] = 16.5;
  Write(doc_);
  EXPECT_NE(Error().find("field 'width' has the wrong type"), std::string::npos);
  doc_["width"] = 1e300;
  Write(doc_);
  EXPECT_NE(Error().find("field 'width'"), std::string::npos);
  doc_["width"] = 16;
  doc_["num_frames"] = uint64_t{1} << 63;
  Write(doc_);
  EXPECT_NE(Error().find("field 'num_frames' is out of range"), std::string::npos);
}

class CorruptEpisode : public CorruptManifest {
 protected:
  std::string EpisodeDir() {
    return JoinPath(JoinPath(dir_, "episodes"), EpisodeId("reach", "canonical", 0));
  }
  nlohmann::json Meta() {
    return nlohmann::json::parse(*ReadFile(JoinPath(EpisodeDir(), "episode.json")));
  }
  std::string ErrorWith(const nlohmann::json& meta) {
    EXPECT_TRUE(WriteFileAtomic(JoinPath(EpisodeDir(), "episode.json"), meta.dump()).ok());
    auto ep = ReadEpisode(EpisodeDir());
    EXPECT_FALSE(ep.ok());
    return std::string(ep.status().message());
  }
};

TEST_F(CorruptEpisode, HugeOrNegativeFrameCount) {
  auto m = Meta();
  m["num_frames"] = 2147483647;
  EXPECT_NE(ErrorWith(m).find("out of range"), std::string::npos);
  m["num_frames"] = -3;
  EXPECT_NE(ErrorWith(m).find("out of range"), std::string::npos);
}

TEST_F(CorruptEpisode, MissingFrameName) {
  auto m = Meta();
  m["files"]["arm/000099.png"] = m["files"]["arm/000001.png"];
  m["files"].erase("arm/000001.png");
  EXPECT_NE(ErrorWith(m).find("does not list 'arm/000001.png'"), std::string::npos);
}

TEST_F(CorruptEpisode, FileNameLeavingTheEpisode) {
  auto m = Meta();
  m["files"]["../../../etc/passwd"] = m["files"]["arm/000001.png"];
  EXPECT_NE(ErrorWith(m).find("leaves the episode"), std::string::npos);
}

TEST_F(CorruptEpisode, StatesArrayOfTheWrongShape) {
  const std::string bad = NpyEncode(NpyFromFloats(std::vector<float>(8, 0.f), {2, 4}));
  auto m = Meta();
  m["files"]["states.npy"]["size"] = bad.size();
  ASSERT_TRUE(WriteFileAtomic(JoinPath(EpisodeDir(), "states.npy"), bad).ok());
  EXPECT_NE(ErrorWith(m).find("wrong shape"), std::string::npos);
}

TEST_F(CorruptManifest, CorruptFrameFailsChecksumVerification) {
  Episode ep =
      *ReadEpisode(JoinPath(JoinPath(dir_, "episodes"), EpisodeId("reach", "canonical", 0)));
  std::string png = *ReadFile(ep.ArmFramePath(1));
  png[png.size() / 2] ^= 0x5A;  // same size, different bytes
  ASSERT_TRUE(WriteFileAtomic(ep.ArmFramePath(1), png).ok());
  EXPECT_TRUE(ReadEpisode(ep.dir, Verify::kSizes).ok());
  auto checked = ReadEpisode(ep.dir, Verify::kChecksums);
  ASSERT_FALSE(checked.ok());
  EXPECT_NE(checked.status().message().find("sha256"), absl::string_view::npos);
  ASSERT_TRUE(WriteFileAtomic(ep.ArmFramePath(1), png.substr(1)).ok());  // truncated
  EXPECT_NE(ReadEpisode(ep.dir, Verify::kSizes).status().message().find("bytes"),
            absl::string_view::npos);
}

}  // namespace
}  // namespace vicx
