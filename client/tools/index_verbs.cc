// `vicx index build|add|info|ann`: flags -> core/data/store_builder.h and core/ann/.
#include <chrono>
#include <cstdio>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/tools/cli.h"
#include "core/ann/ann_index.h"
#include "core/base/file_util.h"
#include "core/data/store.h"
#include "core/data/store_builder.h"
#include "core/encoders/arm_mask.h"
#include "core/encoders/encoder.h"

namespace vicx {
namespace {

void IndexFlags(FlagSet& f, StoreBuildOptions& o, std::string& tasks, std::string& arms,
                int64_t& threads, bool& quiet) {
  f.String("tasks", &tasks, "comma-separated tasks to index (default: all)");
  f.String("embodiment", &arms,
           "comma-separated arms to index, as the dataset names them (default: all)");
  f.Bool("include-failures", &o.include_failures, "also index episodes whose expert failed");
  f.Int("threads", &threads, "encoding threads");
  f.Bool("quiet", &quiet, "no progress bar");
}

absl::Status ApplyIndexFlags(StoreBuildOptions& o, const std::string& tasks,
                             const std::string& arms, int64_t threads, bool quiet) {
  if (threads < 1 || threads > 64)
    return absl::InvalidArgumentError("--threads: must be within 1..64");
  o.threads = int(threads);
  o.tasks = SplitList(tasks);
  o.embodiments = SplitList(arms);
  o.progress = !quiet;
  return absl::OkStatus();
}

int IndexBuild(int argc, char** argv) {
  StoreBuildOptions o;
  std::string dataset, out, tasks, arms, dtype = "f32";
  int64_t shards = 1, threads = 2;
  bool quiet = false;
  FlagSet f("vicx index build",
            "Encodes every arm-only frame of a dataset with the frozen encoder\n"
            "and writes a new sharded reference store.");
  f.String("dataset", &dataset, "dataset directory (required)");
  f.String("out", &out, "store directory to create (required; must not exist)");
  f.Int("shards", &shards, "number of shards (whole episodes per shard, balanced by frames)");
  f.String("encoder", &o.encoder,
           absl::StrCat("frozen image encoder: ", absl::StrJoin(EncoderNames(), ", "),
                        " (pose-cnn:FILE: that weights file)"));
  f.String("dtype", &dtype, "stored feature type: f32 or f16");
  f.Int("arm-morph", &o.arm_morph,
        "grow (> 0) or shrink (< 0) the arm by this many pixels before encoding\n"
        "(training augmentation stores only)");
  int64_t mask_size = o.arm_mask_size;
  f.Int("arm-mask-size", &mask_size,
        "keep each entry's arm mask on an N x N grid, for the context gate's\n"
        "re-ranking (224: a pixel a cell of the 224 px frames; 0: no masks)");
  IndexFlags(f, o, tasks, arms, threads, quiet);
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(dataset, "--dataset", "a dataset directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(out, "--out", "a store directory"); !st.ok()) return Fail(st);
  if (shards < 1 || shards > 1024)
    return Fail(absl::InvalidArgumentError("--shards: must be within 1..1024"));
  auto dt = ParseDtype(dtype);
  if (!dt.ok())
    return Fail(absl::InvalidArgumentError(absl::StrCat("--dtype: ", dt.status().message())));
  o.dtype = *dt;
  o.shards = int(shards);
  if (o.arm_morph < -16 || o.arm_morph > 16)
    return Fail(absl::InvalidArgumentError("--arm-morph: must be within -16..16"));
  if (mask_size < 0 || mask_size > kMaxArmMaskSize) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--arm-mask-size: must be within 0..", kMaxArmMaskSize, " (0: no masks)")));
  }
  o.arm_mask_size = int(mask_size);
  if (absl::Status st = ApplyIndexFlags(o, tasks, arms, threads, quiet); !st.ok()) return Fail(st);
  if (absl::Status st = BuildStore(dataset, out, o); !st.ok()) return Fail(st);
  auto store = ReferenceStore::Open(out);
  if (!store.ok()) return Fail(store.status());
  std::printf("store %s: %lld entries in %d shards, %d-D %s features, encoder %s\n", out.c_str(),
              (long long)(*store)->size(), (*store)->num_shards(), (*store)->dim(),
              DtypeName((*store)->dtype()), (*store)->encoder_id().c_str());
  return 0;
}

int IndexAdd(int argc, char** argv) {
  StoreBuildOptions o;
  std::string dataset, store_dir, tasks, arms;
  int64_t threads = 2;
  bool quiet = false;
  FlagSet f("vicx index add",
            "Appends the episodes of a dataset that the store does not hold yet\n"
            "as one new shard (the store's own encoder is used).");
  f.String("store", &store_dir, "store directory (required)");
  f.String("dataset", &dataset, "dataset directory (required)");
  IndexFlags(f, o, tasks, arms, threads, quiet);
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(dataset, "--dataset", "a dataset directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(store_dir, "--store", "a store directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = ApplyIndexFlags(o, tasks, arms, threads, quiet); !st.ok()) return Fail(st);
  auto added = AddToStore(store_dir, dataset, o);
  if (!added.ok()) return Fail(added.status());
  std::printf("added %d episodes to %s\n", *added, store_dir.c_str());
  return 0;
}

int IndexInfo(int argc, char** argv) {
  std::string store_dir;
  FlagSet f("vicx index info", "Opens a store (checking every shard's sha256) and describes it.");
  f.String("store", &store_dir, "store directory (required)");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(store_dir, "--store", "a store directory"); !st.ok())
    return Fail(st);
  auto store = ReferenceStore::Open(store_dir);
  if (!store.ok()) return Fail(store.status());
  const ReferenceStore& s = **store;
  std::printf(
      "store %s: OK\n  encoder %s\n  %lld entries, %zu episodes, %d-D %s features, %d patch "
      "values, arm morph %d px, arm masks %s\n",
      store_dir.c_str(), s.encoder_id().c_str(), (long long)s.size(), s.episodes().size(), s.dim(),
      DtypeName(s.dtype()), s.patch_dim(), s.arm_morph(),
      s.mask_width() > 0 ? absl::StrCat(s.mask_width(), " x ", s.mask_height()).c_str() : "none");
  for (int i = 0; i < s.num_shards(); ++i)
    std::printf("  shard %d: %lld entries\n", i, (long long)s.shard_size(i));
  std::printf("  state bounds (p1..p99):");
  for (int k = 0; k < kStateDim; ++k)
    std::printf(" [%.3f, %.3f]", s.bounds().lo[k], s.bounds().hi[k]);
  std::printf("\n");
  return 0;
}

int IndexAnn(int argc, char** argv) {
  std::string store_dir, out;
  AnnOptions o;
  int threads = 2;
  FlagSet f("vicx index ann",
            "Builds an approximate-search index (FAISS HNSW) over a store's features, for\n"
            "vicx-server --ann-index. The file records the store it was built from.");
  f.String("store", &store_dir, "store directory (required)");
  f.String("out", &out, "index file to write (default: STORE/ann-KIND.faiss)");
  f.String("kind", &o.kind, std::string("index kind: ") + AnnKinds());
  f.Int("m", &o.hnsw_m, "HNSW graph degree");
  f.Int("ef-construction", &o.ef_construction, "HNSW build beam width");
  f.Int("threads", &threads, "build threads");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(store_dir, "--store", "a store directory"); !st.ok())
    return Fail(st);
  if (threads < 1 || threads > 64)
    return Fail(absl::InvalidArgumentError("--threads: must be within 1..64"));
  if (o.hnsw_m < 4 || o.hnsw_m > 128)
    return Fail(absl::InvalidArgumentError("--m: must be within 4..128"));
  if (o.ef_construction < 8 || o.ef_construction > 4096)
    return Fail(absl::InvalidArgumentError("--ef-construction: must be within 8..4096"));
  o.build_threads = threads;
  if (out.empty()) out = JoinPath(store_dir, absl::StrCat("ann-", o.kind, ".faiss"));
  auto store = ReferenceStore::Open(store_dir);
  if (!store.ok()) return Fail(store.status());
  const auto t0 = std::chrono::steady_clock::now();
  auto index = AnnIndex::Build(**store, o);
  if (!index.ok()) return Fail(index.status());
  if (absl::Status st = (*index)->Save(out); !st.ok()) return Fail(st);
  std::printf("index %s: %s over %lld entries, built in %.1f s\n", out.c_str(),
              (*index)->kind().c_str(), (long long)(*index)->size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

}  // namespace

int IndexCommand(int argc, char** argv) {
  const std::string sub = argc >= 1 ? argv[0] : "";
  if (sub == "build") return IndexBuild(argc - 1, argv + 1);
  if (sub == "add") return IndexAdd(argc - 1, argv + 1);
  if (sub == "info") return IndexInfo(argc - 1, argv + 1);
  if (sub == "ann") return IndexAnn(argc - 1, argv + 1);
  return Fail(absl::InvalidArgumentError(
      absl::StrCat("index: unknown sub-verb '", sub, "' (known: build, add, info, ann)")));
}

}  // namespace vicx
