#include "client/data/collect.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/data/dataset.h"
#include "core/testing/run_process.h"
#include "core/testing/test_tmp.h"
#include "sim/env.h"

namespace vicx {
namespace {

CollectOptions Tiny(const std::string& out) {
  CollectOptions o;
  o.out_dir = out;
  o.tasks = {{"reach", 3}, {"drawer-open", 1}};
  o.width = 48;
  o.height = 48;
  o.progress = false;
  return o;
}

std::map<std::string, std::string> EpisodeDigests(const std::string& dir) {
  auto man = ReadManifest(dir);
  EXPECT_TRUE(man.ok()) << man.status();
  return man.ok() ? man->episode_json_sha256 : std::map<std::string, std::string>{};
}

TEST(Collect, WritesAVerifiableDatasetMatchingTheSimulator) {
  const std::string out = testing::ScratchDir();
  auto sum = RunCollect(Tiny(out));
  ASSERT_TRUE(sum.ok()) << sum.status();
  EXPECT_TRUE(sum->complete);
  EXPECT_EQ(sum->planned, 4);
  EXPECT_EQ(sum->collected, 4);
  auto man = ReadManifest(out);
  ASSERT_TRUE(man.ok()) << man.status();
  ASSERT_EQ(man->episodes.size(), 4u);
  EXPECT_EQ(man->total_frames, sum->total_frames);
  // Every episode verifies, and its states are exactly what the simulator produces.
  sim::EnvOptions eo;
  eo.task = "reach";
  auto env = std::move(sim::Env::Create(eo)).value();
  for (const EpisodeMeta& m : man->episodes) {
    auto ep = ReadEpisode(JoinPath(JoinPath(out, "episodes"), m.id), Verify::kChecksums);
    ASSERT_TRUE(ep.ok()) << ep.status();
    EXPECT_TRUE(ep->meta.success) << m.id;
    EXPECT_EQ(ep->meta.width, 48);
    if (m.task != "reach") continue;
    env->Reset(m.seed);
    for (size_t i = 0; i < ep->states.size(); ++i) {
      ASSERT_EQ(ep->states[i], env->State()) << m.id << " frame " << i;
      if (i + 1 < ep->states.size()) env->Step(env->ExpertAction());
    }
    EXPECT_TRUE(env->succeeded());
    auto frame = ReadPng(ep->ArmFramePath(0));
    ASSERT_TRUE(frame.ok());
    EXPECT_EQ(frame->width, 48);
  }
}

TEST(Collect, ResumesWithoutRedoingOrDuplicating) {
  const std::string out = testing::ScratchDir();
  CollectOptions o = Tiny(out);
  o.max_new_episodes = 2;
  auto first = RunCollect(o);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_FALSE(first->complete);
  EXPECT_FALSE(PathExists(JoinPath(out, "manifest.json")));
  const std::string ep0 = JoinPath(JoinPath(out, "episodes"), EpisodeId("reach", "canonical", 0));
  struct stat before;
  ASSERT_EQ(::stat(JoinPath(ep0, "episode.json").c_str(), &before), 0);
  // A stale half-written episode from a crash is discarded and redone.
  ASSERT_TRUE(
      MakeDirs(JoinPath(JoinPath(out, "episodes"), ".tmp-reach-canonical-s000002/arm")).ok());
  o.max_new_episodes = -1;
  auto second = RunCollect(o);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_TRUE(second->complete);
  EXPECT_EQ(second->already_done, 2);
  EXPECT_EQ(second->collected, 2);
  struct stat after;
  ASSERT_EQ(::stat(JoinPath(ep0, "episode.json").c_str(), &after), 0);
  EXPECT_EQ(before.st_ino, after.st_ino);  // committed episodes are left alone
  auto names = ListDir(JoinPath(out, "episodes"));
  EXPECT_EQ(names->size(), 4u);  // no duplicates, no temp dirs
  EXPECT_EQ(EpisodeDigests(out).size(), 4u);
  // A third run has nothing to do.
  auto third = RunCollect(o);
  ASSERT_TRUE(third.ok());
  EXPECT_EQ(third->collected, 0);
}

TEST(Collect, SeveralArmsGiveExactCrossArmPairs) {
  const std::string out = testing::ScratchDir();
  CollectOptions o = Tiny(out);
  o.tasks = {{"reach", 2}};
  o.embodiment = "canonical,family:3";
  auto sum = RunCollect(o);
  ASSERT_TRUE(sum.ok()) << sum.status();
  EXPECT_EQ(sum->collected, 4);
  const std::string eps = JoinPath(out, "episodes");
  for (const char* seed : {"s000000", "s000001"}) {
    auto a = ReadEpisode(JoinPath(eps, absl::StrCat("reach-canonical-", seed)));
    auto b = ReadEpisode(JoinPath(eps, absl::StrCat("reach-family-3-", seed)));
    ASSERT_TRUE(a.ok() && b.ok()) << a.status() << b.status();
    EXPECT_EQ(b->meta.embodiment, "family:3");
    EXPECT_EQ(a->states, b->states);  // the same rollout, frame for frame
    EXPECT_NE(ReadPng(a->ArmFramePath(0))->pixels, ReadPng(b->ArmFramePath(0))->pixels);
    // The mask travels with the frame, and every lit arm pixel lies inside it.
    ASSERT_TRUE(b->meta.has_mask);
    const Image arm = *ReadPng(b->ArmFramePath(0)), mask = *ReadPng(b->MaskFramePath(0));
    ASSERT_EQ(mask.channels, 1);
    int robot = 0;
    for (size_t i = 0; i < mask.pixels.size(); ++i) {
      robot += mask.pixels[i] == 255;
      const bool lit = arm.pixels[3 * i] | arm.pixels[3 * i + 1] | arm.pixels[3 * i + 2];
      if (lit) {
        ASSERT_EQ(mask.pixels[i], 255) << "pixel " << i;
      }
    }
    EXPECT_GT(robot, 0);
  }
  EXPECT_EQ(RunCollect(o)->collected, 0);  // resumes as one plan
  o.embodiment = "canonical,family:3,canonical";
  EXPECT_NE(RunCollect(o).status().message().find("--embodiment: 'canonical' given twice"),
            absl::string_view::npos);
  o.embodiment = "canonical,family:03";
  EXPECT_NE(RunCollect(o).status().message().find("--embodiment"), absl::string_view::npos);
}

TEST(Collect, PlansFromBeforeMasksResumeWithoutThem) {
  const std::string out = testing::ScratchDir();
  CollectOptions o = Tiny(out);
  o.masks = false;
  o.max_new_episodes = 1;
  ASSERT_TRUE(RunCollect(o).ok());
  // Such a plan has no "masks" field at all.
  const std::string plan_path = JoinPath(out, "collect.json");
  nlohmann::json plan = nlohmann::json::parse(*ReadFile(plan_path));
  plan.erase("masks");
  ASSERT_TRUE(WriteFileAtomic(plan_path, plan.dump()).ok());
  o.max_new_episodes = -1;
  o.masks = true;
  EXPECT_NE(RunCollect(o).status().message().find("(masks differ)"), absl::string_view::npos);
  o.masks = false;
  auto sum = RunCollect(o);
  ASSERT_TRUE(sum.ok()) << sum.status();
  EXPECT_TRUE(sum->complete);
  auto ep = ReadEpisode(JoinPath(JoinPath(out, "episodes"), "reach-canonical-s000000"));
  ASSERT_TRUE(ep.ok()) << ep.status();
  EXPECT_FALSE(ep->meta.has_mask);
}

TEST(Collect, ParallelWorkersProduceTheSameDataset) {
  const std::string dir = testing::ScratchDir();
  const std::string a = dir + "/one", b = dir + "/two";
  // Forked workers first: a process must not fork collect workers after it rendered itself.
  CollectOptions o = Tiny(b);
  o.workers = 2;
  auto sum = RunCollect(o);
  ASSERT_TRUE(sum.ok()) << sum.status();
  EXPECT_EQ(sum->collected, 4);
  o.out_dir = a;
  o.workers = 1;
  ASSERT_TRUE(RunCollect(o).ok());
  EXPECT_EQ(EpisodeDigests(a), EpisodeDigests(b));
}

TEST(Collect, StrayEntriesDoNotBlockCompletion) {
  const std::string out = testing::ScratchDir();
  ASSERT_TRUE(MakeDirs(JoinPath(out, "episodes")).ok());
  ASSERT_TRUE(WriteFileAtomic(JoinPath(JoinPath(out, "episodes"), "notes.txt"), "mine").ok());
  auto sum = RunCollect(Tiny(out));
  ASSERT_TRUE(sum.ok()) << sum.status();
  EXPECT_TRUE(sum->complete);
  EXPECT_EQ(ReadManifest(out)->episodes.size(), 4u);  // only the planned episodes
}

TEST(Collect, SecondWriterOnTheSameDirectoryIsRefused) {
  const std::string out = testing::ScratchDir();
  ASSERT_TRUE(MakeDirs(out).ok());
  auto lock = FileLock::Acquire(JoinPath(out, ".lock"));
  ASSERT_TRUE(lock.ok());
  const pid_t pid = ::fork();  // flock is per open file description: try from another process
  if (pid == 0) {
    auto st = RunCollect(Tiny(out)).status();
    ::_exit(st.code() == absl::StatusCode::kFailedPrecondition &&
                    st.message().find("locked") != absl::string_view::npos
                ? 0
                : 1);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

TEST(Collect, RefusesADifferentPlanInTheSameDirectory) {
  const std::string out = testing::ScratchDir();
  CollectOptions o = Tiny(out);
  o.max_new_episodes = 1;
  ASSERT_TRUE(RunCollect(o).ok());
  o.width = 64;
  auto st = RunCollect(o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("width"), absl::string_view::npos);
}

TEST(Collect, ValidatesOptions) {
  CollectOptions o = Tiny(testing::ScratchDir());
  o.tasks = {{"reachh", 2}};
  EXPECT_NE(RunCollect(o).status().message().find("unknown task 'reachh'"),
            absl::string_view::npos);
  o = Tiny(o.out_dir);
  o.embodiment = "chrome";
  EXPECT_NE(RunCollect(o).status().message().find("--embodiment"), absl::string_view::npos);
  o = Tiny(o.out_dir);
  o.workers = 0;
  EXPECT_NE(RunCollect(o).status().message().find("--workers"), absl::string_view::npos);
  o = Tiny(o.out_dir);
  o.camera = "corner5";
  EXPECT_NE(RunCollect(o).status().message().find("--camera"), absl::string_view::npos);
  EXPECT_FALSE(PathExists(JoinPath(o.out_dir, "collect.json")));  // a typo does not stick
  o = Tiny(o.out_dir);
  o.tasks = {{"sweep-soccer-into-hole", 2}};  // our own stress scene: Meta-World has none
  o.scene_dir = "/tmp";
  o.embodiment = "metaworld";
  EXPECT_EQ(RunCollect(o).status().message(),
            "--scene-dir: task 'sweep-soccer-into-hole' is our own scene, with no Meta-World file");
  o = Tiny(o.out_dir);
  o.scene_dir = "/tmp";
  for (const char* ours : {"canonical", "industrial"}) {
    o.embodiment = ours;  // drawn in our scenes: Meta-World's files draw their own arm
    EXPECT_NE(RunCollect(o).status().message().find(
                  absl::StrCat("--embodiment: '", ours, "' is drawn in our own scenes")),
              absl::string_view::npos);
  }
  o = Tiny(o.out_dir);
  o.embodiment = "metaworld";  // Meta-World's arm without its scene files
  EXPECT_NE(RunCollect(o).status().message().find("give --scene-dir"), absl::string_view::npos);
  o = Tiny("");
  EXPECT_NE(RunCollect(o).status().message().find("--out"), absl::string_view::npos);
  EXPECT_FALSE(ParseTaskCounts("reach:x", 5).ok());
  EXPECT_EQ(ParseTaskCounts("reach:3,basketball", 5)->at(1).second, 5);
}

TEST(Collect, UnwritableOutputIsAClearErrorWithNoPartialFiles) {
  const std::string dir = testing::ScratchDir();
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "blocker"), "a file where a directory should be").ok());
  auto st = RunCollect(Tiny(JoinPath(dir, "blocker/ds"))).status();
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("blocker"), absl::string_view::npos);
  EXPECT_EQ(*ListDir(dir), std::vector<std::string>{"blocker"});  // nothing else was created
  EXPECT_EQ(*ReadFile(JoinPath(dir, "blocker")), "a file where a directory should be");
}

// A full disk (a write past 512 bytes of a file fails, see SpawnLogged) stops `vicx collect` with
// an error naming the file; no episode is half there, and the same command with room finishes.
TEST(Collect, AFullDiskIsAClearErrorAndTheSameCommandFinishes) {
  const std::string dir = testing::ScratchDir();
  const std::string out = JoinPath(dir, "ds");
  const std::vector<std::string> args = {VICX_BIN,   "collect", "--out",   out,
                                         "--tasks",  "reach:3", "--width", "48",
                                         "--height", "48",      "--quiet"};
  const std::string log = JoinPath(dir, "full.log");
  const int rc = testing::RunLogged(args, log, /*file_size_limit=*/512);
  const std::string text = *ReadFile(log);
  EXPECT_GT(rc, 0) << "exit " << rc << " (-1: a signal)\n" << text;
  EXPECT_NE(text.find("File too large"), std::string::npos) << text;
  EXPECT_FALSE(PathExists(JoinPath(out, "manifest.json")));
  auto names = ListDir(JoinPath(out, "episodes"));
  if (names.ok()) {
    for (const std::string& n : *names) {
      EXPECT_EQ(n.find(".tmp"), std::string::npos) << n;  // partial episodes are removed
      EXPECT_TRUE(ReadEpisode(JoinPath(JoinPath(out, "episodes"), n), Verify::kChecksums).ok())
          << n;
    }
  }
  ASSERT_EQ(testing::RunLogged(args, JoinPath(dir, "resume.log")), 0)
      << *ReadFile(JoinPath(dir, "resume.log"));
  auto man = ReadManifest(out);
  ASSERT_TRUE(man.ok()) << man.status();
  EXPECT_EQ(man->episodes.size(), 3u);
}

// Kills a real `vicx collect` process mid-run, then resumes it with the same command.
TEST(Collect, SurvivesSigkillAndResumes) {
  const std::string out = testing::ScratchDir();
  const std::vector<std::string> args = {VICX_BIN,   "collect", "--out",   out,
                                         "--tasks",  "reach:6", "--width", "48",
                                         "--height", "48",      "--quiet"};
  auto spawn = [&]() {
    const pid_t pid = ::fork();
    if (pid == 0) {
      std::vector<char*> argv;
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    return pid;
  };
  const pid_t pid = spawn();
  // Wait until at least one episode is committed, then kill without warning.
  const std::string episodes = JoinPath(out, "episodes");
  for (int i = 0; i < 400; ++i) {
    auto names = ListDir(episodes);
    int committed = 0;
    if (names.ok()) {
      for (const auto& n : *names) committed += n.rfind(".tmp-", 0) != 0;
    }
    if (committed >= 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "collect finished before it could be killed";
  EXPECT_FALSE(PathExists(JoinPath(out, "manifest.json")));
  const pid_t again = spawn();
  ::waitpid(again, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  auto man = ReadManifest(out);
  ASSERT_TRUE(man.ok()) << man.status();
  EXPECT_EQ(man->episodes.size(), 6u);
  for (const auto& e : man->episodes) {
    EXPECT_TRUE(ReadEpisode(JoinPath(episodes, e.id), Verify::kChecksums).ok()) << e.id;
  }
}

}  // namespace
}  // namespace vicx
