#include "client/eval/eval_grid.h"

#include <algorithm>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "sim/task_registry.h"

namespace vicx {

std::string EvalRun::Key() const {
  return absl::StrCat(task, "/", sim::EmbodimentName(embodiment), "/", TranslatorName(translator),
                      "/", seed);
}

EvalGrid DefaultGrid() {
  EvalGrid g;
  g.tasks = sim::EvaluationTaskNames();
  g.tasks.push_back(kStressTask);
  g.embodiments = {sim::Embodiment::kCanonical, sim::Embodiment::kIndustrial};
  g.translators = {TranslatorKind::kTrue, TranslatorKind::kV2t5, TranslatorKind::kV2t0,
                   TranslatorKind::kKnn};
  return g;
}

EvalGrid QuickGrid() {
  EvalGrid g;
  g.tasks = {"button-press-topdown", "door-close", "handle-press"};
  g.embodiments = {sim::Embodiment::kCanonical};
  g.translators = {TranslatorKind::kTrue, TranslatorKind::kV2t5};
  g.seeds = 2;
  return g;
}

EvalGrid OnMetaWorldScenes(EvalGrid g) {
  const std::vector<std::string> theirs = sim::MetaWorldTaskNames();
  std::erase_if(g.tasks, [&](const std::string& t) {
    return std::find(theirs.begin(), theirs.end(), t) == theirs.end();
  });
  g.embodiments = {sim::DefaultEmbodiment(/*metaworld_scenes=*/true)};
  return g;
}

absl::StatusOr<std::vector<EvalRun>> ExpandGrid(const EvalGrid& g) {
  if (g.tasks.empty()) return absl::InvalidArgumentError("--tasks: no tasks");
  if (g.embodiments.empty()) return absl::InvalidArgumentError("--embodiments: no embodiments");
  if (g.translators.empty()) return absl::InvalidArgumentError("--translators: no translators");
  if (g.seeds < 1 || g.seeds > 100000) {
    return absl::InvalidArgumentError("--seeds: must be within 1..100000");
  }
  const std::vector<std::string> known = sim::AllTaskNames();
  for (const std::string& t : g.tasks) {
    if (std::find(known.begin(), known.end(), t) == known.end()) {
      return absl::InvalidArgumentError(absl::StrCat("--tasks: unknown task '", t, "'"));
    }
  }
  std::vector<EvalRun> runs;
  for (sim::Embodiment e : g.embodiments) {
    for (const std::string& t : g.tasks) {
      for (int s = 0; s < g.seeds; ++s) {
        for (TranslatorKind k : g.translators)
          runs.push_back({t, e, k, g.seed_start + uint64_t(s)});
      }
    }
  }
  return runs;
}

absl::StatusOr<Shard> ParseShard(const std::string& text) {
  std::vector<std::string> parts = absl::StrSplit(text, '/');
  Shard s;
  if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &s.index) ||
      !absl::SimpleAtoi(parts[1], &s.count) || s.count < 1 || s.index < 0 || s.index >= s.count) {
    return absl::InvalidArgumentError(
        absl::StrCat("--shard: '", text, "' is not I/N with 0 <= I < N (e.g. 0/2)"));
  }
  return s;
}

std::vector<EvalRun> SelectShard(const std::vector<EvalRun>& runs, const Shard& shard) {
  std::vector<EvalRun> out;
  for (size_t i = size_t(shard.index); i < runs.size(); i += size_t(shard.count)) {
    out.push_back(runs[i]);
  }
  return out;
}

}  // namespace vicx
