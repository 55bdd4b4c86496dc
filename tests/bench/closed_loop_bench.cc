// Closed-loop VICX in one process (Algorithm 2 with the clean oracle planner): success rate and
// penalized planning count (the paper's Appendix B.2) per task and translator.
//   closed_loop_bench --store S [--model models/v2t-icon-cpu] [--tasks a,b] [--seeds 3]
//                     [--translators true,v2t5,v2t0,knn] [--budget 10] [--horizon 50]
// Translators: true (the plan's true states: the upper bound), v2t5 / v2t0 (V2T-ICON with 5 / no
// references), knn (the mean state of the top-5 references).
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_split.h"
#include "client/cli.h"
#include "client/closed_loop.h"
#include "client/eval_metrics.h"
#include "client/oracle_planner.h"
#include "client/plan_translators.h"
#include "core/flags.h"
#include "core/math_threads.h"
#include "core/store.h"
#include "core/translator.h"
#include "core/v2t/engine.h"
#include "sim/task_registry.h"

using namespace vicx;

int main(int argc, char** argv) {
  std::string store_dir, model_dir = "models/v2t-icon-cpu", tasks,
                         translators = "true,v2t5,v2t0,knn", emb = "canonical";
  int seeds = 3;
  ClosedLoopOptions o;
  FlagSet f("closed_loop_bench", "Closed-loop success rate and PPC per task and translator.");
  f.String("store", &store_dir, "reference store (required)");
  f.String("model", &model_dir, "V2T-ICON model directory");
  f.String("tasks", &tasks, "comma-separated tasks (default: the paper's 9 evaluation tasks)");
  f.Int("seeds", &seeds, "seeds per task (0..seeds-1)");
  f.String("translators", &translators, "comma-separated: true, v2t5, v2t0, knn");
  f.String("embodiment", &emb, "canonical or industrial");
  f.Int("budget", &o.budget, "planning cycles C");
  f.Int("horizon", &o.horizon, "plan frames after the first");
  DegradationFlags deg;
  deg.Register(f);
  if (int rc = ParseOrExit(f, argc - 1, argv + 1); rc >= 0) return rc;
  if (store_dir.empty()) return Fail(absl::InvalidArgumentError("--store: required"));
  auto profile = deg.Resolve();
  if (!profile.ok()) return Fail(profile.status());
  SetMathThreads(1);
  spdlog::set_default_logger(spdlog::stderr_color_mt("bench"));  // the table alone on stdout
  auto embodiment = sim::ParseEmbodiment(emb);
  if (!embodiment.ok()) return Fail(embodiment.status());
  auto store = ReferenceStore::Open(store_dir);
  if (!store.ok()) return Fail(store.status());
  auto engine = v2t::Engine::Load(model_dir, (*store)->encoder_id());
  if (!engine.ok()) return Fail(engine.status());
  auto tr = Translator::Create(store->get(), engine->get());
  if (!tr.ok()) return Fail(tr.status());
  const std::vector<std::string> names =
      tasks.empty() ? sim::EvaluationTaskNames()
                    : std::vector<std::string>(absl::StrSplit(tasks, ',', absl::SkipEmpty()));
  const std::vector<std::string> methods = absl::StrSplit(translators, ',', absl::SkipEmpty());
  std::vector<TranslatorKind> kinds;
  for (const std::string& m : methods) {
    auto k = ParseTranslator(m);
    if (!k.ok()) return Fail(k.status());
    kinds.push_back(*k);
  }
  OracleOptions oo;
  oo.profile = *profile;
  auto planner = OraclePlanner::Create(oo);
  if (!planner.ok()) return Fail(planner.status());
  std::map<std::string, std::vector<RunOutcome>> total;  // method -> every run
  std::printf("| task | %s |\n|---|", translators.c_str());
  for (size_t i = 0; i < methods.size(); ++i) std::printf("---|");
  std::printf("\n");
  for (const std::string& name : names) {
    RenderedSimOptions so;
    so.task = name;
    so.embodiment = *embodiment;
    auto sim = MakeRenderedSim(so);
    if (!sim.ok()) return Fail(sim.status());
    std::printf("| %s |", name.c_str());
    for (size_t mi = 0; mi < methods.size(); ++mi) {
      const std::string& m = methods[mi];
      const TranslateFn fn = MakeTranslateFn(kinds[mi], TranslationBackend{tr->get(), nullptr},
                                             SegmentMethod::kMask, *embodiment);
      std::vector<RunOutcome> runs;
      for (int s = 0; s < seeds; ++s) {
        o.seed = uint64_t(100000 + s);  // seeds never used for training data
        sim->env->Reset(o.seed);
        auto r = RunClosedLoop(*sim->env, *sim->renderer, **planner, fn, o);
        if (!r.ok()) return Fail(r.status());
        runs.push_back({r->success, r->cycles});
      }
      total[m].insert(total[m].end(), runs.begin(), runs.end());
      auto mt = AggregateRuns(runs, o.budget);
      if (!mt.ok()) return Fail(mt.status());
      std::printf(" SR %d/%d PPC %.2f |", mt->successes, mt->runs, mt->penalized_planning);
      std::fflush(stdout);
    }
    std::printf("\n");
  }
  std::printf("| **overall** |");
  for (const std::string& m : methods) {  // over the union of runs, as the paper aggregates
    auto mt = AggregateRuns(total[m], o.budget);
    if (!mt.ok()) return Fail(mt.status());
    std::printf(" SR %.1f%% PPC %.2f |", 100.0 * mt->success_rate, mt->penalized_planning);
  }
  std::printf("\n");
  return 0;
}
