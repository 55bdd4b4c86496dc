// vicx eval: the grid, the run log (resume, torn lines, merge), the tables, and the real
// `vicx eval` binary killed mid-run and split into shards.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_split.h"
#include "client/eval/eval_grid.h"
#include "client/eval/eval_report.h"
#include "client/eval/eval_run.h"
#include "client/eval/run_log.h"
#include "core/base/file_util.h"
#include "core/image/video.h"
#include "core/testing/run_process.h"
#include "core/testing/test_tmp.h"
#include "sim/task_registry.h"

namespace vicx {
namespace {

using nlohmann::json;

RunRecord Rec(const std::string& task, TranslatorKind k, uint64_t seed, bool ok, int cycles) {
  RunRecord r;
  r.run = {task, sim::Embodiment::kCanonical, k, seed};
  r.success = ok;
  r.cycles = cycles;
  r.cycle_steps.assign(size_t(cycles), 10);
  r.steps = 10 * cycles;
  return r;
}

TEST(EvalGrid, DefaultIsThePapersProtocolAndShardsPartitionIt) {
  auto runs = ExpandGrid(DefaultGrid());
  ASSERT_TRUE(runs.ok());
  EXPECT_EQ(runs->size(), 10u * 2 * 20 * 4);  // (9 + stress) tasks x 2 embodiments x 20 seeds x 4
  std::set<std::string> keys;
  for (const EvalRun& r : *runs) keys.insert(r.Key());
  EXPECT_EQ(keys.size(), runs->size());
  EXPECT_EQ(keys.count("door-close/industrial/v2t0/100019"), 1u);
  std::set<std::string> union_of_shards;
  size_t total = 0;
  for (int i = 0; i < 3; ++i) {
    for (const EvalRun& r : SelectShard(*runs, {i, 3})) {
      union_of_shards.insert(r.Key());
      ++total;
    }
  }
  EXPECT_EQ(union_of_shards, keys);
  EXPECT_EQ(total, keys.size());  // disjoint
  for (const char* bad : {"", "1", "2/2", "-1/2", "a/b", "1/0"}) {
    EXPECT_EQ(ParseShard(bad).status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
  EvalGrid g = QuickGrid();
  g.tasks = {"no-such-task"};
  EXPECT_NE(ExpandGrid(g).status().message().find("--tasks"), absl::string_view::npos);
}

TEST(EvalGrid, OnMetaWorldScenesLeavesOutWhatTheyCannotRun) {
  const EvalGrid g = OnMetaWorldScenes(DefaultGrid());
  EXPECT_EQ(g.tasks, sim::EvaluationTaskNames());  // the stress task is ours alone
  EXPECT_EQ(g.embodiments, std::vector<sim::Embodiment>{sim::Embodiment::kMetaWorld});
  EXPECT_EQ(g.translators, DefaultGrid().translators);
}

TEST(EvalCommand, SceneDirRefusesWhatItCannotRunBeforeAnyFile) {
  const std::string dir = testing::ScratchDir();
  EvalOptions o;
  o.out_dir = JoinPath(dir, "eval");
  o.grid = QuickGrid();
  o.grid.translators = {TranslatorKind::kTrue};
  o.grid.embodiments = {sim::Embodiment::kMetaWorld};
  o.scene_dir = "/nonexistent-metaworld";
  EXPECT_EQ(RunEval(o).status().code(), absl::StatusCode::kNotFound);
  o.scene_dir = dir;
  o.grid.tasks = {std::string(kStressTask)};
  EXPECT_EQ(RunEval(o).status().message(),
            "--scene-dir: task 'sweep-soccer-into-hole' is our own scene, with no Meta-World file");
  o.grid.tasks = QuickGrid().tasks;
  o.grid.embodiments = {sim::Embodiment::kCanonical};  // our arm is not in Meta-World's files
  EXPECT_NE(RunEval(o).status().message().find("--embodiments: 'canonical' is drawn in our own"),
            absl::string_view::npos);
  o.scene_dir.clear();
  o.grid.embodiments = {sim::Embodiment::kMetaWorld};  // nor Meta-World's arm in ours
  EXPECT_NE(RunEval(o).status().message().find("--embodiments: 'metaworld' is the arm of"),
            absl::string_view::npos);
  EXPECT_FALSE(PathExists(o.out_dir));
}

TEST(RunLog, AppendsResumesDropsATornLineAndRefusesMixing) {
  const std::string dir = testing::ScratchDir();
  const std::string path = JoinPath(dir, "runs.jsonl");
  const json settings = {{"budget", 10}, {"horizon", 50}};
  {
    auto log = RunLog::Open(path, settings);
    ASSERT_TRUE(log.ok()) << log.status();
    ASSERT_TRUE(log->Append(Rec("reach", TranslatorKind::kTrue, 1, true, 2)).ok());
    ASSERT_TRUE(log->Append(Rec("reach", TranslatorKind::kTrue, 2, false, 10)).ok());
    EXPECT_EQ(log->Append(Rec("reach", TranslatorKind::kTrue, 2, false, 10)).code(),
              absl::StatusCode::kAlreadyExists);  // never counted twice
  }
  // A kill in the middle of a write leaves a line without its newline.
  {
    const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::write(fd, "{\"key\":\"reach/can", 17), 17);
    ::close(fd);
  }
  {
    auto log = RunLog::Open(path, settings);
    ASSERT_TRUE(log.ok()) << log.status();
    EXPECT_EQ(log->done().size(), 2u);
    ASSERT_TRUE(log->Append(Rec("reach", TranslatorKind::kTrue, 3, true, 1)).ok());
  }
  auto c = ReadRunLog(path);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_FALSE(c->dropped_torn_line);
  ASSERT_EQ(c->records.size(), 3u);
  EXPECT_EQ(c->records[2].run.seed, 3u);
  EXPECT_EQ(c->records[1].cycles, 10);

  // Other settings: refused, naming the setting.
  auto other = RunLog::Open(path, json{{"budget", 5}, {"horizon", 50}});
  EXPECT_EQ(other.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(other.status().message().find("budget: 10 vs 5"), absl::string_view::npos)
      << other.status();

  // A malformed complete line is an error, not silently skipped.
  ASSERT_TRUE(WriteFileAtomic(path, *ReadFile(path) + "not json\n").ok());
  EXPECT_EQ(ReadRunLog(path).status().code(), absl::StatusCode::kDataLoss);
}

TEST(RunLog, MergeJoinsShardsAndRefusesConflicts) {
  RunLogContents a, b;
  a.settings = b.settings = json{{"budget", 10}};
  a.records = {Rec("reach", TranslatorKind::kTrue, 1, true, 1)};
  b.records = {Rec("reach", TranslatorKind::kTrue, 2, true, 3),
               Rec("reach", TranslatorKind::kTrue, 1, true, 1)};  // overlap, same outcome
  auto m = MergeRunLogs({a, b}, {"a", "b"});
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->records.size(), 2u);
  b.records[1].success = false;
  b.records[1].cycles = 10;
  b.records[1].cycle_steps.assign(10, 1);
  EXPECT_EQ(MergeRunLogs({a, b}, {"a", "b"}).status().code(),
            absl::StatusCode::kFailedPrecondition);
  b.settings = json{{"budget", 5}};
  EXPECT_NE(MergeRunLogs({a, b}, {"a", "b"}).status().message().find("other settings"),
            absl::string_view::npos);
}

TEST(EvalReport, TablesCarryHandComputedSrAndPpc) {
  RunLogContents c;
  c.settings = json{{"budget", 10}};
  // button-press: N=5 succeeds at cycles 1 and 3 and fails once: SR 2/3, PPC (1+3+10)/3.
  c.records = {Rec("button-press", TranslatorKind::kV2t5, 1, true, 1),
               Rec("button-press", TranslatorKind::kV2t5, 2, true, 3),
               Rec("button-press", TranslatorKind::kV2t5, 3, false, 10),
               Rec("button-press", TranslatorKind::kV2t0, 1, false, 10),
               Rec("door-close", TranslatorKind::kV2t5, 1, true, 2),
               Rec(kStressTask, TranslatorKind::kV2t5, 1, false, 10)};
  const std::string dir = testing::ScratchDir();
  auto md = WriteEvalReport(c, dir);
  ASSERT_TRUE(md.ok()) << md.status();
  const std::string csv = *ReadFile(JoinPath(dir, "table2-context-canonical.csv"));
  EXPECT_NE(csv.find("button-press,0.6667,0.0000,4.6667,10.0000,3,1"), std::string::npos) << csv;
  // Overall over the 4 non-stress N=5 runs: SR 3/4, PPC (1+3+10+2)/4 = 4; stress kept apart.
  EXPECT_NE(csv.find("overall,0.7500,0.0000,4.0000,10.0000,4,1"), std::string::npos) << csv;
  EXPECT_NE(csv.find(std::string(kStressTask) + ",0.0000,,10.0000,,1,0"), std::string::npos) << csv;
  EXPECT_NE(md->find("| **Overall** | 75.0% | 0.0% | 4.00 | 10.00 |"), std::string::npos) << *md;
  for (const char* f : {"table1-sr.md", "table1-sr.csv", "summary.csv", "chart-overall.png",
                        "chart-context.png", "report.md"}) {
    EXPECT_TRUE(PathExists(JoinPath(dir, f))) << f;
  }
  EXPECT_FALSE(PathExists(JoinPath(dir, "table3-context-industrial.md")));  // no industrial runs
  EXPECT_EQ(WriteEvalReport(RunLogContents{c.settings, {}, false}, dir).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

// ---- The real binary: `vicx eval` with the in-process oracle and true-state replay (no model
// or store needed), small renders.

std::vector<std::string> EvalArgs(const std::string& out, const std::vector<std::string>& extra) {
  std::vector<std::string> a = {VICX_BIN,        "eval",   "--out",         out,
                                "--planner",     "oracle", "--tasks",       "reach,door-close",
                                "--seeds",       "3",      "--embodiments", "canonical",
                                "--translators", "true",   "--width",       "48",
                                "--height",      "48",     "--horizon",     "30",
                                "--workers",     "1",      "--quiet",       "--prompts",
                                VICX_PROMPTS};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

// key -> (success, cycles, steps)
std::map<std::string, std::tuple<bool, int, int>> Outcomes(const std::string& runs) {
  std::map<std::string, std::tuple<bool, int, int>> out;
  auto c = ReadRunLog(runs);
  EXPECT_TRUE(c.ok()) << c.status();
  if (!c.ok()) return out;
  for (const RunRecord& r : c->records) out[r.run.Key()] = {r.success, r.cycles, r.steps};
  return out;
}

TEST(EvalCommand, KilledRunResumesAndShardsMergeToTheSingleRun) {
  const std::string dir = testing::ScratchDir();
  const std::string single = JoinPath(dir, "single");
  ASSERT_EQ(testing::RunLogged(EvalArgs(single, {}), JoinPath(dir, "single.log")), 0)
      << *ReadFile(JoinPath(dir, "single.log"));
  const auto expected = Outcomes(JoinPath(single, "runs.jsonl"));
  ASSERT_EQ(expected.size(), 6u);
  for (const auto& [key, o] : expected) {
    EXPECT_TRUE(std::get<0>(o)) << key;  // true-state replay solves these
  }
  EXPECT_TRUE(PathExists(JoinPath(single, "table1-sr.md")));

  // Killed after its first recorded run, then the same command again.
  const std::string killed = JoinPath(dir, "killed");
  const pid_t pid = testing::SpawnLogged(EvalArgs(killed, {}), JoinPath(dir, "killed.log"));
  const std::string runs = JoinPath(killed, "runs.jsonl");
  for (int i = 0; i < 1200; ++i) {
    auto text = ReadFile(runs);
    if (text.ok() && std::count(text->begin(), text->end(), '\n') >= 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  const size_t before = Outcomes(runs).size();
  EXPECT_GE(before, 1u);
  EXPECT_LT(before, 6u);
  ASSERT_EQ(testing::RunLogged(EvalArgs(killed, {}), JoinPath(dir, "resume.log")), 0)
      << *ReadFile(JoinPath(dir, "resume.log"));
  EXPECT_NE(ReadFile(JoinPath(dir, "resume.log"))->find("done before"), std::string::npos);
  EXPECT_EQ(Outcomes(runs), expected);  // nothing lost, nothing twice, same outcomes

  // Two shards merged equal the single run; the second also writes its per-run videos, which
  // change nothing recorded.
  for (int i = 0; i < 2; ++i) {
    const std::string out = JoinPath(dir, "shard" + std::to_string(i));
    std::vector<std::string> extra = {"--shard", std::to_string(i) + "/2"};
    if (i == 1) extra.push_back("--videos");
    ASSERT_EQ(testing::RunLogged(EvalArgs(out, extra), out + ".log"), 0) << *ReadFile(out + ".log");
    EXPECT_EQ(Outcomes(JoinPath(out, "runs.jsonl")).size(), 3u);
  }
  auto videos = ListDir(JoinPath(dir, "shard1/videos"));
  ASSERT_TRUE(videos.ok()) << videos.status();
  ASSERT_EQ(videos->size(), 3u);
  for (const std::string& v : *videos) {
    EXPECT_TRUE(absl::EndsWith(v, ".mp4") && v.find(".tmp.") == std::string::npos) << v;
    auto frames = ReadVideoFrames(JoinPath(dir, "shard1/videos/" + v), 1000);
    ASSERT_TRUE(frames.ok()) << v << ": " << frames.status();
    EXPECT_GT(frames->size(), 10u) << v;
  }
  EXPECT_FALSE(PathExists(JoinPath(dir, "shard0/videos")));
  const std::string merged = JoinPath(dir, "merged");
  ASSERT_EQ(testing::RunLogged(
                {VICX_BIN, "eval", "merge", "--inputs",
                 JoinPath(dir, "shard0/runs.jsonl") + "," + JoinPath(dir, "shard1/runs.jsonl"),
                 "--out", merged},
                JoinPath(dir, "merge.log")),
            0)
      << *ReadFile(JoinPath(dir, "merge.log"));
  EXPECT_EQ(Outcomes(JoinPath(merged, "runs.jsonl")), expected);
  EXPECT_EQ(*ReadFile(JoinPath(merged, "table1-sr.csv")),
            *ReadFile(JoinPath(single, "table1-sr.csv")));

  // Other settings into the same directory are refused.
  EXPECT_NE(testing::RunLogged(EvalArgs(single, {"--budget", "3"}), JoinPath(dir, "mixed.log")), 0);
  EXPECT_NE(ReadFile(JoinPath(dir, "mixed.log"))->find("other settings"), std::string::npos);
  // Bad flags name themselves.
  EXPECT_EQ(testing::RunLogged(EvalArgs(single, {"--shard", "3/2"}), JoinPath(dir, "bad.log")), 2);
  EXPECT_NE(ReadFile(JoinPath(dir, "bad.log"))->find("--shard"), std::string::npos);
  EXPECT_EQ(testing::RunLogged(EvalArgs(single, {"--translators", "true,magic"}),
                               JoinPath(dir, "bad.log")),
            2);
  EXPECT_NE(ReadFile(JoinPath(dir, "bad.log"))->find("magic"), std::string::npos);
}

// A full disk (a write past 1 KiB of a file fails, see SpawnLogged) stops vicx eval with an error
// that names the file; no temporary file is left, and the same command with room again
// finishes with nothing lost or counted twice.
TEST(EvalCommand, AFullDiskIsAClearErrorAndTheSameCommandFinishes) {
  const std::string dir = testing::ScratchDir();
  const std::string out = JoinPath(dir, "eval");
  const std::string log = JoinPath(dir, "full.log");
  const int rc = testing::RunLogged(EvalArgs(out, {}), log, /*file_size_limit=*/1024);
  const std::string text = *ReadFile(log);
  EXPECT_GT(rc, 0) << "exit " << rc << " (-1: a signal)\n" << text;
  EXPECT_NE(text.find("File too large"), std::string::npos) << text;
  EXPECT_NE(text.find(out), std::string::npos) << text;  // names the file it could not write
  auto names = ListDir(out);
  ASSERT_TRUE(names.ok()) << names.status();
  for (const std::string& name : *names) {
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
  }
  const size_t recorded = Outcomes(JoinPath(out, "runs.jsonl")).size();
  EXPECT_LT(recorded, 6u);

  ASSERT_EQ(testing::RunLogged(EvalArgs(out, {}), JoinPath(dir, "resume.log")), 0)
      << *ReadFile(JoinPath(dir, "resume.log"));
  const auto outcomes = Outcomes(JoinPath(out, "runs.jsonl"));
  EXPECT_EQ(outcomes.size(), 6u);
  for (const auto& [key, o] : outcomes) EXPECT_TRUE(std::get<0>(o)) << key;
  EXPECT_TRUE(PathExists(JoinPath(out, "table1-sr.md")));
}

// An output path that cannot be a directory (a file is in the way) is refused before anything
// is written.
TEST(EvalCommand, AnUnusableOutputDirectoryIsAClearErrorWithNoFiles) {
  const std::string dir = testing::ScratchDir();
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "blocker"), "a file").ok());
  const std::string log = JoinPath(dir, "eval.log");
  EXPECT_GT(testing::RunLogged(EvalArgs(JoinPath(dir, "blocker/eval"), {}), log), 0);
  EXPECT_NE(ReadFile(log)->find("blocker"), std::string::npos) << *ReadFile(log);
  EXPECT_EQ(*ListDir(dir), (std::vector<std::string>{"blocker", "eval.log"}));
  EXPECT_EQ(*ReadFile(JoinPath(dir, "blocker")), "a file");
}

}  // namespace
}  // namespace vicx
