// The evaluation grid of `vicx eval`: tasks x embodiments x seeds x translators, one closed-loop
// run each, and how a grid is split into shards.
//
// The default reproduces the paper's protocol: its 9 evaluation tasks plus our
// sweep-soccer-into-hole stress task, 20 seeds, both embodiments, and the four translators of
// client/loop/plan_translators.h compared in the same harness. Seeds start at 100000, far from the
// seeds the expert datasets were collected with. A run is named by its key
// "task/embodiment/translator/seed", which is what resuming and merging match on.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/loop/plan_translators.h"
#include "sim/embodiment.h"

namespace vicx {

inline constexpr char kStressTask[] = "sweep-soccer-into-hole";
inline constexpr uint64_t kEvalSeedStart = 100000;

struct EvalRun {
  std::string task;
  sim::Embodiment embodiment = sim::Embodiment::kCanonical;
  TranslatorKind translator = TranslatorKind::kV2t5;
  uint64_t seed = 0;
  std::string Key() const;
};

struct EvalGrid {
  std::vector<std::string> tasks;
  std::vector<sim::Embodiment> embodiments;
  std::vector<TranslatorKind> translators;
  int seeds = 20;
  uint64_t seed_start = kEvalSeedStart;
};

EvalGrid DefaultGrid();
// A few minutes on two cores: 3 tasks, 2 seeds, canonical, true-state replay and V2T-ICON N = 5.
EvalGrid QuickGrid();
// `g` as it applies to Meta-World's scenes: without the tasks they have no file for (our stress
// task), on the canonical embodiment only (their arm is Meta-World's own Sawyer).
EvalGrid OnMetaWorldScenes(EvalGrid g);

// Every run, in a fixed order (embodiment, task, seed, translator). Errors on an empty axis.
absl::StatusOr<std::vector<EvalRun>> ExpandGrid(const EvalGrid& grid);

struct Shard {
  int index = 0;
  int count = 1;
};
// "i/n" with 0 <= i < n; errors name --shard.
absl::StatusOr<Shard> ParseShard(const std::string& text);
// The runs of one shard: every n-th run starting at i, so shards get similar mixes of tasks.
std::vector<EvalRun> SelectShard(const std::vector<EvalRun>& runs, const Shard& shard);

}  // namespace vicx
