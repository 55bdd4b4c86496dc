// `vicx index` end to end on real, tiny datasets: collect -> build -> search -> add.
#include <gtest/gtest.h>

#include "client/data/collect.h"
#include "core/base/file_util.h"
#include "core/data/dataset.h"
#include "core/data/store.h"
#include "core/data/store_builder.h"
#include "core/encoders/encoder.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

std::string Collect(const std::string& dir, std::vector<std::pair<std::string, int64_t>> tasks,
                    uint64_t seed_start, const std::string& arms = "canonical") {
  CollectOptions o;
  o.out_dir = dir;
  o.embodiment = arms;
  o.tasks = std::move(tasks);
  o.seed_start = seed_start;
  o.width = o.height = 64;
  o.progress = false;
  auto sum = RunCollect(o);
  EXPECT_TRUE(sum.ok()) << sum.status();
  return dir;
}

TEST(Index, AMaskReadingEncoderIsFedTheDatasetsMasks) {
  const std::string root = testing::ScratchDir();
  const std::string train = Collect(JoinPath(root, "train"), {{"reach", 2}}, 0);
  StoreBuildOptions o;
  o.progress = false;
  o.encoder = "silhouette-mask";
  ASSERT_TRUE(BuildStore(train, JoinPath(root, "masked"), o).ok());
  o.encoder = "silhouette";
  ASSERT_TRUE(BuildStore(train, JoinPath(root, "plain"), o).ok());
  auto masked = ReferenceStore::Open(JoinPath(root, "masked"));
  auto plain = ReferenceStore::Open(JoinPath(root, "plain"));
  ASSERT_TRUE(masked.ok() && plain.ok());
  EXPECT_EQ((*masked)->encoder_id(), (*MakeEncoder("silhouette-mask"))->id().ToString());
  int differ = 0;
  for (uint32_t row = 0; row < 20; ++row) {
    const Hit h{0, row, 0};
    auto ep = ReadEpisode(JoinPath(JoinPath(train, "episodes"), (*masked)->episode(h).id));
    ASSERT_TRUE(ep.ok()) << ep.status();
    ImageFeatures want;
    ASSERT_TRUE((*MakeEncoder("silhouette-mask"))
                    ->Encode(*ReadPng(ep->MaskFramePath(int((*masked)->frame(h)))), &want)
                    .ok());
    std::vector<float> got(size_t((*masked)->dim())), lit(size_t((*plain)->dim()));
    (*masked)->feature(h, got.data());
    (*plain)->feature(h, lit.data());
    for (size_t i = 0; i < got.size(); ++i) ASSERT_NEAR(got[i], want.global[i], 1e-6f) << i;
    differ += got != lit;  // the canonical arm's dark joints are arm only in the mask
  }
  EXPECT_GT(differ, 10);
}

TEST(Index, BuildSearchAndAdd) {
  const std::string root = testing::ScratchDir();
  const std::string train = Collect(JoinPath(root, "train"), {{"reach", 3}}, 0);
  const std::string more = Collect(JoinPath(root, "more"), {{"drawer-open", 1}}, 50);
  const std::string store_dir = JoinPath(root, "store");
  StoreBuildOptions o;
  o.shards = 2;
  o.progress = false;
  ASSERT_TRUE(BuildStore(train, store_dir, o).ok());
  EXPECT_EQ(BuildStore(train, store_dir, o).code(), absl::StatusCode::kAlreadyExists);
  auto store = ReferenceStore::Open(store_dir);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ(store->get()->num_shards(), 2);
  EXPECT_EQ(store->get()->episodes().size(), 3u);
  const std::string first_ep = store->get()->episodes()[0].id;
  // A stored frame's own feature finds itself first, unless its episode is excluded.
  Hit h{0, 5, 0};
  std::vector<float> q(size_t(store->get()->dim()));
  store->get()->feature(h, q.data());
  std::vector<std::vector<Hit>> hits;
  ASSERT_TRUE(store->get()->Search(q.data(), 1, 5, {}, &hits).ok());
  EXPECT_EQ(hits[0][0].shard, 0u);
  EXPECT_EQ(hits[0][0].row, 5u);
  EXPECT_NEAR(hits[0][0].score, 1.0f, 1e-5);
  SearchFilter leave_out;
  leave_out.exclude_episodes = {store->get()->episode(hits[0][0]).id};
  ASSERT_TRUE(store->get()->Search(q.data(), 1, 5, leave_out, &hits).ok());
  for (const Hit& x : hits[0])
    EXPECT_NE(store->get()->episode(x).id, leave_out.exclude_episodes[0]);
  store->reset();

  auto added = AddToStore(store_dir, more, o);
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_EQ(*added, 1);
  EXPECT_EQ(*AddToStore(store_dir, more, o), 0);  // nothing new the second time
  auto grown = ReferenceStore::Open(store_dir);
  ASSERT_TRUE(grown.ok());
  EXPECT_EQ(grown->get()->num_shards(), 3);
  EXPECT_EQ(grown->get()->episodes()[3].task, "drawer-open");
  EXPECT_EQ(grown->get()->episodes()[0].id, first_ep);
  EXPECT_EQ(grown->get()->encoder_id(), (*MakeEncoder(kDefaultEncoder))->id().ToString());
}

TEST(Index, RefusesAStoreOfAnotherEncoder) {
  const std::string root = testing::ScratchDir();
  const std::string train = Collect(JoinPath(root, "train"), {{"reach", 1}}, 0);
  const std::string store_dir = JoinPath(root, "store");
  StoreBuildOptions o;
  o.progress = false;
  ASSERT_TRUE(BuildStore(train, store_dir, o).ok());
  // Pretend the store was built by a different version of the encoder.
  const std::string man_path = JoinPath(store_dir, "manifest.json");
  std::string man = *ReadFile(man_path);
  const std::string id = (*MakeEncoder(kDefaultEncoder))->id().ToString();
  man.replace(man.find(id), id.size(), "silhouette/v0[old]{}");
  ASSERT_TRUE(WriteFileAtomic(man_path, man).ok());
  auto st = AddToStore(store_dir, train, o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("encoder mismatch"), absl::string_view::npos);
  o.encoder = "no-such-encoder";
  EXPECT_FALSE(BuildStore(train, JoinPath(root, "other"), o).ok());
  o.encoder = "hog";
  o.tasks = {"basketball"};
  EXPECT_NE(BuildStore(train, JoinPath(root, "other"), o).message().find("no task 'basketball'"),
            absl::string_view::npos);
}

TEST(Index, IndexesOnlyTheArmsNamed) {
  const std::string root = testing::ScratchDir();
  const std::string data = Collect(JoinPath(root, "data"), {{"reach", 2}}, 0, "canonical,family:3");
  StoreBuildOptions o;
  o.progress = false;
  o.embodiments = {"family:3"};
  ASSERT_TRUE(BuildStore(data, JoinPath(root, "family"), o).ok());
  auto store = ReferenceStore::Open(JoinPath(root, "family"));
  ASSERT_TRUE(store.ok());
  ASSERT_EQ((*store)->episodes().size(), 2u);
  for (const auto& e : (*store)->episodes()) EXPECT_EQ(e.embodiment, "family:3");
  o.embodiments = {"industrial"};
  EXPECT_NE(
      BuildStore(data, JoinPath(root, "none"), o).message().find("no episodes of arm 'industrial'"),
      absl::string_view::npos);
}

}  // namespace
}  // namespace vicx
