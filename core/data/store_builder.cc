#include "core/data/store_builder.h"

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/progress.h"
#include "core/base/status_macros.h"
#include "core/encoders/arm_mask.h"
#include "core/encoders/encoder.h"

namespace vicx {
namespace {

struct Selected {
  EpisodeMeta meta;
  uint32_t store_index;  // index in the store's episode table
};

// The episodes of the dataset to encode, in manifest order.
absl::StatusOr<std::vector<EpisodeMeta>> SelectEpisodes(const DatasetManifest& man,
                                                        const StoreBuildOptions& o) {
  const std::set<std::string> tasks(o.tasks.begin(), o.tasks.end());
  const std::set<std::string> arms(o.embodiments.begin(), o.embodiments.end());
  std::set<std::string> arms_seen;
  std::vector<EpisodeMeta> out;
  for (const EpisodeMeta& e : man.episodes) {
    arms_seen.insert(e.embodiment);
    if (!tasks.empty() && !tasks.count(e.task)) continue;
    if (!arms.empty() && !arms.count(e.embodiment)) continue;
    if (!e.success && !o.include_failures) continue;
    out.push_back(e);
  }
  for (const std::string& t : tasks) {
    if (!man.frames_per_task.count(t)) {
      return absl::InvalidArgumentError(absl::StrCat("--tasks: the dataset has no task '", t, "'"));
    }
  }
  for (const std::string& a : arms) {
    if (!arms_seen.count(a)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--embodiment: the dataset has no episodes of arm '", a, "'"));
    }
  }
  return out;
}

// How the frames of a store are encoded: the store's own settings when adding to one.
struct EncodeSettings {
  int arm_morph = 0;
  int mask_width = 0, mask_height = 0;  // the arm mask grid; 0 x 0: no masks
};

// Encodes every frame of `episodes` into `shard` (appending), in parallel over episodes.
absl::Status EncodeInto(const std::string& dataset_dir, const std::vector<Selected>& episodes,
                        const ImageEncoder& encoder, const EncodeSettings& how, int threads,
                        Progress* progress, ShardData* shard) {
  struct Encoded {
    std::vector<float> features, patches, states;
    std::vector<uint32_t> frames;
    std::vector<uint64_t> masks;
  };
  std::vector<Encoded> results(episodes.size());
  std::atomic<size_t> next{0};
  std::mutex mu;
  absl::Status error;
  auto work = [&] {
    ImageFeatures f;
    while (true) {
      const size_t i = next++;
      if (i >= episodes.size()) return;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (!error.ok()) return;
      }
      auto fail = [&](const absl::Status& st) {
        std::lock_guard<std::mutex> lock(mu);
        if (error.ok()) error = st;
      };
      auto ep = ReadEpisode(JoinPath(JoinPath(dataset_dir, "episodes"), episodes[i].meta.id));
      if (!ep.ok()) return fail(ep.status());
      Encoded& r = results[i];
      for (int fi = 0; fi < ep->meta.num_frames; ++fi) {
        auto img = ReadModelFrame(*ep, fi, encoder.reads_mask());
        if (img.ok() && how.arm_morph != 0) img = MorphArm(*img, how.arm_morph);
        if (!img.ok()) return fail(img.status());
        if (absl::Status st = encoder.Encode(*img, &f); !st.ok()) {
          return fail(
              absl::Status(st.code(), absl::StrCat(ep->ArmFramePath(fi), ": ", st.message())));
        }
        r.features.insert(r.features.end(), f.global.begin(), f.global.end());
        r.patches.insert(r.patches.end(), f.patches.begin(), f.patches.end());
        r.states.insert(r.states.end(), ep->states[fi].begin(), ep->states[fi].end());
        r.frames.push_back(uint32_t(fi));
        if (how.mask_width > 0) {
          auto mask = MakeArmMask(*img, how.mask_width, how.mask_height);
          if (!mask.ok()) return fail(mask.status());
          r.masks.insert(r.masks.end(), mask->bits.begin(), mask->bits.end());
        }
      }
      if (progress) {
        std::lock_guard<std::mutex> lock(mu);
        progress->Advance(1, ep->meta.num_frames);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, threads); ++t) pool.emplace_back(work);
  for (auto& th : pool) th.join();
  VICX_RETURN_IF_ERROR(error);
  shard->dim = encoder.global_dim();
  shard->patch_dim = encoder.grid_h() * encoder.grid_w() * encoder.patch_dim();
  shard->mask_width = how.mask_width;
  shard->mask_height = how.mask_height;
  for (size_t i = 0; i < episodes.size(); ++i) {
    Encoded& r = results[i];
    shard->features.insert(shard->features.end(), r.features.begin(), r.features.end());
    shard->patches.insert(shard->patches.end(), r.patches.begin(), r.patches.end());
    shard->states.insert(shard->states.end(), r.states.begin(), r.states.end());
    shard->frame.insert(shard->frame.end(), r.frames.begin(), r.frames.end());
    shard->masks.insert(shard->masks.end(), r.masks.begin(), r.masks.end());
    shard->episode.insert(shard->episode.end(), r.frames.size(), episodes[i].store_index);
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status BuildStore(const std::string& dataset_dir, const std::string& store_dir,
                        const StoreBuildOptions& o) {
  if (o.shards < 1 || o.shards > 1024)
    return absl::InvalidArgumentError("--shards: must be within 1..1024");
  if (o.threads < 1 || o.threads > 64)
    return absl::InvalidArgumentError("--threads: must be within 1..64");
  if (o.arm_morph < -16 || o.arm_morph > 16)
    return absl::InvalidArgumentError("--arm-morph: must be within -16..16");
  if (o.arm_mask_size < 0 || o.arm_mask_size > kMaxArmMaskSize) {
    return absl::InvalidArgumentError(
        absl::StrCat("--arm-mask-size: must be within 0..", kMaxArmMaskSize, " (0: no masks)"));
  }
  if (PathExists(store_dir)) {
    return absl::AlreadyExistsError(absl::StrCat("--out: '", store_dir, "' already exists"));
  }
  VICX_ASSIGN_OR_RETURN(std::unique_ptr<ImageEncoder> encoder, MakeEncoder(o.encoder));
  VICX_ASSIGN_OR_RETURN(DatasetManifest man, ReadManifest(dataset_dir));
  VICX_ASSIGN_OR_RETURN(std::vector<EpisodeMeta> chosen, SelectEpisodes(man, o));
  if (chosen.empty())
    return absl::InvalidArgumentError("no episodes to index (check --tasks and --embodiment)");
  std::vector<StoreEpisode> table;
  for (const auto& e : chosen) table.push_back({e.id, e.task, e.embodiment});
  // Greedy balance by frames: each episode goes to the currently smallest shard.
  const int k = std::min<int>(o.shards, int(chosen.size()));
  std::vector<std::vector<Selected>> per_shard(static_cast<size_t>(k));
  std::vector<int64_t> load(static_cast<size_t>(k), 0);
  for (size_t i = 0; i < chosen.size(); ++i) {
    const size_t s = size_t(std::min_element(load.begin(), load.end()) - load.begin());
    per_shard[s].push_back({chosen[i], uint32_t(i)});
    load[s] += chosen[i].num_frames;
  }
  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("index", int64_t(chosen.size()), 0);
  std::vector<ShardData> shards(static_cast<size_t>(k));
  for (int s = 0; s < k; ++s) {
    VICX_RETURN_IF_ERROR(EncodeInto(dataset_dir, per_shard[size_t(s)], *encoder,
                                    {o.arm_morph, o.arm_mask_size, o.arm_mask_size}, o.threads,
                                    progress.get(), &shards[size_t(s)]));
  }
  if (progress) progress->Finish();
  StoreWriteOptions wo;
  wo.dtype = o.dtype;
  wo.arm_morph = o.arm_morph;
  return WriteStore(store_dir, encoder->id().ToString(), table, shards, wo);
}

absl::StatusOr<int> AddToStore(const std::string& store_dir, const std::string& dataset_dir,
                               const StoreBuildOptions& o) {
  VICX_ASSIGN_OR_RETURN(auto store, ReferenceStore::Open(store_dir, /*verify_checksums=*/false));
  VICX_ASSIGN_OR_RETURN(std::unique_ptr<ImageEncoder> encoder, MakeEncoderFor(store->encoder_id()));
  // New entries must look like the old ones: the store's own arm morph and mask grid apply.
  const EncodeSettings how{store->arm_morph(), store->mask_width(), store->mask_height()};
  VICX_ASSIGN_OR_RETURN(DatasetManifest man, ReadManifest(dataset_dir));
  VICX_ASSIGN_OR_RETURN(std::vector<EpisodeMeta> chosen, SelectEpisodes(man, o));
  std::set<std::string> known;
  for (const auto& e : store->episodes()) known.insert(e.id);
  std::vector<Selected> todo;
  std::vector<StoreEpisode> fresh;
  uint32_t next = uint32_t(store->episodes().size());
  for (const auto& e : chosen) {
    if (known.count(e.id)) continue;
    todo.push_back({e, next++});
    fresh.push_back({e.id, e.task, e.embodiment});
  }
  if (todo.empty()) return 0;
  store.reset();
  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("index add", int64_t(todo.size()), 0);
  ShardData shard;
  VICX_RETURN_IF_ERROR(
      EncodeInto(dataset_dir, todo, *encoder, how, o.threads, progress.get(), &shard));
  if (progress) progress->Finish();
  VICX_RETURN_IF_ERROR(AppendShard(store_dir, fresh, shard));
  return int(todo.size());
}

}  // namespace vicx
