// End to end over real sockets: `vicx eval` starts vicx-server (a tiny model and store written
// to disk) and vicx-videogen, and runs closed-loop VICX for one task and two seeds; and the
// oracle over gRPC plans exactly what it plans in process (determinism per seed and cycle).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <atomic>
#include <map>
#include <thread>

#include "client/eval/run_log.h"
#include "client/eval/service_process.h"
#include "client/loop/oracle_planner.h"
#include "client/rpc/grpc_planner.h"
#include "core/base/file_util.h"
#include "core/calibration/calibration.h"
#include "core/data/store.h"
#include "core/testing/run_process.h"
#include "core/testing/test_tmp.h"
#include "server/test/tiny_bundle.h"
#include "sim/expert_rollout.h"

namespace vicx {
namespace {

TEST(EvalEndToEnd, ThreePartiesOverLoopback) {
  const std::string dir = testing::ScratchDir();
  auto bundle = server::testing::MakeTinyBundle(JoinPath(dir, "bundle"));
  ASSERT_TRUE(bundle.ok()) << bundle.status();
  const std::string out = JoinPath(dir, "eval"), log = JoinPath(dir, "eval.log");
  const int rc = testing::RunLogged({VICX_BIN,        "eval",
                                     "--out",         out,
                                     "--store",       bundle->store_dir,
                                     "--model",       bundle->model_dir,
                                     "--tasks",       "reach",
                                     "--seeds",       "2",
                                     "--embodiments", "canonical",
                                     "--translators", "true,v2t5,knn",
                                     "--width",       "64",
                                     "--height",      "64",
                                     "--horizon",     "30",
                                     "--budget",      "3",
                                     "--workers",     "2",
                                     "--quiet",       "--prompts",
                                     VICX_PROMPTS},
                                    log);
  ASSERT_EQ(rc, 0) << *ReadFile(log);
  auto c = ReadRunLog(JoinPath(out, "runs.jsonl"));
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_EQ(c->records.size(), 6u);
  for (const RunRecord& r : c->records) {
    EXPECT_GE(r.cycles, 1);
    EXPECT_LE(r.cycles, 3);
    if (r.run.translator == TranslatorKind::kTrue) {
      EXPECT_TRUE(r.success) << r.run.Key();
    }
  }
  // The settings name the served model and the oracle's profile (the default, generative).
  EXPECT_EQ(c->settings["model_id"].get<std::string>().size(), 16u);
  EXPECT_EQ(c->settings["planner"]["profile"]["name"], "generative");
  // Both services ran as separate processes and logged.
  EXPECT_NE(ReadFile(JoinPath(out, "logs/vicx-server.log"))->find("loaded"), std::string::npos);
  EXPECT_NE(ReadFile(JoinPath(out, "logs/vicx-videogen.log"))->find("profile 'generative'"),
            std::string::npos);
  EXPECT_NE(ReadFile(log)->find("| `reach` |"), std::string::npos);  // the table on stdout
}

TEST(EvalEndToEnd, ALocalServiceThatDiesSaysHowAndWhereItsLogIs) {
  const std::string dir = testing::ScratchDir();
  const std::string log = JoinPath(dir, "videogen.log");
  auto videogen = ServiceProcess::Start(VICX_VIDEOGEN, {"--width", "64", "--height", "64"}, log,
                                        std::chrono::seconds(60));
  ASSERT_TRUE(videogen.ok()) << videogen.status();
  EXPECT_TRUE((*videogen)->CheckRunning().ok());
  ASSERT_EQ(::kill((*videogen)->pid(), SIGKILL), 0);
  absl::Status st;
  for (int i = 0; i < 100 && st.ok(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    st = (*videogen)->CheckRunning();
  }
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable) << st;
  EXPECT_NE(st.message().find("vicx-videogen was killed by signal 9"), std::string::npos) << st;
  EXPECT_NE(st.message().find(log), std::string::npos) << st;
  EXPECT_EQ((*videogen)->CheckRunning(), st);  // reaped once, reported the same from then on
  EXPECT_EQ((*videogen)->pid(), -1);
}

TEST(EvalEndToEnd, VideogenPlansWhatTheOraclePlansInProcess) {
  const std::string dir = testing::ScratchDir();
  auto videogen = ServiceProcess::Start(
      VICX_VIDEOGEN,
      {"--profile", "generative", "--width", "64", "--height", "64", "--max-concurrent", "2"},
      JoinPath(dir, "videogen.log"), std::chrono::seconds(60));
  ASSERT_TRUE(videogen.ok()) << videogen.status();
  auto remote = GrpcPlanner::Connect({(*videogen)->address()});
  ASSERT_TRUE(remote.ok());
  ASSERT_TRUE((*remote)->WaitForServing(std::chrono::seconds(20)).ok());
  OracleOptions oo;
  oo.profile = *NamedProfile("generative");
  oo.render.width = oo.render.height = 64;
  auto local = OraclePlanner::Create(oo);
  ASSERT_TRUE(local.ok());

  RenderedSimOptions so;
  so.task = "door-close";
  so.embodiment = sim::Embodiment::kIndustrial;
  so.render = oo.render;
  auto sim = MakeRenderedSim(so);
  ASSERT_TRUE(sim.ok());
  sim->env->Reset(100007);
  for (int i = 0; i < 12; ++i) sim->env->Step(sim->env->ExpertAction());
  const sim::Snapshot snap = sim->env->Save();
  for (int cycle : {1, 2, 3}) {
    PlanRequest req;
    req.snapshot = &snap;
    req.task = so.task;
    req.embodiment = so.embodiment;
    req.seed = 100007;
    req.cycle = cycle;
    req.num_frames = 21;
    ASSERT_TRUE(
        sim->renderer->RenderRgb(sim->env->model(), sim->env->data(), &req.observation).ok());
    auto a = (*remote)->Plan(req);
    auto b = (*local)->Plan(req);
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_TRUE(b.ok()) << b.status();
    EXPECT_EQ(a->true_states, b->true_states) << cycle;
    ASSERT_EQ(a->frames.size(), b->frames.size());
    for (size_t i = 0; i < a->frames.size(); ++i)
      EXPECT_EQ(a->frames[i].pixels, b->frames[i].pixels);
    EXPECT_TRUE(a->arm_only);
  }
  // Concurrent requests from several threads: each oracle (its own GL context) moves between
  // the server's request threads, one request at a time (a context left bound to the thread
  // that used it last crashed OSMesa here once).
  std::vector<std::thread> threads;
  std::atomic<int> ok{0};
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < 3; ++k) {
        PlanRequest req;
        req.snapshot = &snap;
        req.task = so.task;
        req.embodiment = so.embodiment;
        req.seed = 100007;
        req.cycle = 1 + (t + k) % 3;
        req.num_frames = 11;
        ok += (*remote)->Plan(req).ok();
      }
    });
  }
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(ok.load(), 12);
  // Without a snapshot the endpoint says it is not a video model.
  PlanRequest bare;
  bare.task = "door-close";
  bare.num_frames = 5;
  auto st = (*remote)->Plan(bare).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition) << st;
  EXPECT_NE(st.message().find("oracle_snapshot"), absl::string_view::npos);
  bare.snapshot = &snap;
  bare.num_frames = 1;  // out of range: the field is named
  st = (*remote)->Plan(bare).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("num_frames"), absl::string_view::npos) << st;
}

TEST(EvalEndToEnd, OpenLoopExecutesAnExternalPlanVideo) {
  const std::string dir = testing::ScratchDir();
  auto bundle = server::testing::MakeTinyBundle(JoinPath(dir, "bundle"));
  ASSERT_TRUE(bundle.ok()) << bundle.status();
  auto server = ServiceProcess::Start(VICX_SERVER,
                                      {"--store", bundle->store_dir, "--model", bundle->model_dir},
                                      JoinPath(dir, "server.log"), std::chrono::seconds(60));
  ASSERT_TRUE(server.ok()) << server.status();
  // The "external video": a clean oracle plan of reach from seed 100002, as PNG files.
  OracleOptions oo;
  oo.render.width = oo.render.height = 64;
  auto oracle = OraclePlanner::Create(oo);
  RenderedSimOptions so;
  so.task = "reach";
  so.render = oo.render;
  auto sim = MakeRenderedSim(so);
  ASSERT_TRUE(sim.ok() && oracle.ok());
  sim->env->Reset(100002);
  const sim::Snapshot snap = sim->env->Save();
  PlanRequest req;
  req.snapshot = &snap;
  req.task = "reach";
  req.num_frames = 40;
  auto plan = (*oracle)->Plan(req);
  ASSERT_TRUE(plan.ok());
  const std::string video = JoinPath(dir, "plan");
  ASSERT_TRUE(MakeDirs(video).ok());
  for (size_t i = 0; i < plan->frames.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%04zu.png", i);
    ASSERT_TRUE(WritePngAtomic(JoinPath(video, name), plan->frames[i]).ok());
  }
  const std::string log = JoinPath(dir, "execute.log");
  ASSERT_EQ(testing::RunLogged({VICX_BIN, "execute", video, "--task", "reach", "--seed", "100002",
                                "--server", (*server)->address()},
                               log),
            0)
      << *ReadFile(log);
  EXPECT_NE(ReadFile(log)->find("open loop: reach, 40 plan frames"), std::string::npos)
      << *ReadFile(log);
  EXPECT_EQ(testing::RunLogged({VICX_BIN, "execute", video, "--task", "reach", "--translator",
                                "true", "--server", (*server)->address()},
                               log),
            2);
  EXPECT_NE(ReadFile(log)->find("no true states"), std::string::npos);
}

// A port nobody listens on now (bind to 0, read it back, release it).
int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

// `vicx eval` against a server that goes away mid-evaluation, by `signal` (SIGTERM: a rolling
// restart that finishes the call in flight; SIGKILL: a crash that drops it), and comes back on
// the same address: the client's retries carry every run through, none lost or run twice.
void RestartTheServerMidEvaluation(int signal) {
  const std::string dir = testing::ScratchDir();
  auto bundle = server::testing::MakeTinyBundle(JoinPath(dir, "bundle"));
  ASSERT_TRUE(bundle.ok()) << bundle.status();
  const std::string listen = "127.0.0.1:" + std::to_string(FreePort());
  // No /metrics: its default port would collide with the other tests' servers.
  const std::vector<std::string> server_args = {
      "--store", bundle->store_dir,  "--model", bundle->model_dir, "--grace-ms",
      "1000",    "--metrics-listen", ""};
  auto server = ServiceProcess::Start(VICX_SERVER, server_args, JoinPath(dir, "server1.log"),
                                      std::chrono::seconds(60), listen);
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string out = JoinPath(dir, "eval"), log = JoinPath(dir, "eval.log");
  const pid_t eval = testing::SpawnLogged(
      {VICX_BIN,        "eval",      "--out",         out,         "--server",  listen,
       "--planner",     "oracle",    "--tasks",       "reach",     "--seeds",   "12",
       "--embodiments", "canonical", "--translators", "v2t5",      "--width",   "64",
       "--height",      "64",        "--horizon",     "20",        "--budget",  "2",
       "--workers",     "1",         "--quiet",       "--prompts", VICX_PROMPTS},
      log);
  const std::string runs = JoinPath(out, "runs.jsonl");
  for (int i = 0; i < 2400; ++i) {
    auto text = ReadFile(runs);
    if (text.ok() && std::count(text->begin(), text->end(), '\n') >= 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ::kill((*server)->pid(), signal);
  server->reset();  // reaps it (SIGTERM: it finishes the call in flight, then exits)
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto again = ServiceProcess::Start(VICX_SERVER, server_args, JoinPath(dir, "server2.log"),
                                     std::chrono::seconds(60), listen);
  ASSERT_TRUE(again.ok()) << again.status();
  int status = 0;
  ::waitpid(eval, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << *ReadFile(log);
  auto c = ReadRunLog(runs);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->records.size(), 12u);  // ReadRunLog refuses a run recorded twice
  EXPECT_NE(ReadFile(JoinPath(dir, "server2.log"))->find("TranslateVideo"), std::string::npos)
      << "the restarted server answered part of the evaluation";
}

// `vicx eval` with every translator, the tiny model given a context gate: run with the model in
// each worker (--in-process) and through a vicx-server it starts, every run translates to the
// same states (their digest), and the gate did act (without it, V2T-ICON's states differ).
TEST(EvalEndToEnd, InProcessAndThroughTheServerTranslateAlike) {
  const std::string dir = testing::ScratchDir();
  auto bundle = server::testing::MakeTinyBundle(JoinPath(dir, "bundle"));
  ASSERT_TRUE(bundle.ok()) << bundle.status();
  auto store = ReferenceStore::Open(bundle->store_dir);
  ASSERT_TRUE(store.ok()) << store.status();
  // The tiny store holds drawn arms, which rendered frames resemble only loosely: this gate
  // hands many frames wholly to their (re-ranked) references and weighs the others.
  calib::Calibration gated;
  gated.gate = {true, 0.6, 0.95, "test", 20, 0.35};
  calib::SetCalibratedStore(**store, &gated);
  ASSERT_TRUE(calib::WriteCalibration(bundle->model_dir, gated).ok());
  auto eval = [&](const std::string& name, const std::vector<std::string>& extra) {
    const std::string out = JoinPath(dir, name), log = out + ".log";
    std::vector<std::string> args = {VICX_BIN,        "eval",
                                     "--out",         out,
                                     "--store",       bundle->store_dir,
                                     "--model",       bundle->model_dir,
                                     "--planner",     "oracle",
                                     "--tasks",       "reach",
                                     "--seeds",       "1",
                                     "--embodiments", "canonical,industrial",
                                     "--translators", "true,v2t5,v2t0,knn",
                                     "--width",       "64",
                                     "--height",      "64",
                                     "--horizon",     "20",
                                     "--budget",      "2",
                                     "--workers",     "2",
                                     "--quiet",       "--prompts",
                                     VICX_PROMPTS};
    args.insert(args.end(), extra.begin(), extra.end());
    EXPECT_EQ(testing::RunLogged(args, log), 0) << *ReadFile(log);
    auto c = ReadRunLog(JoinPath(out, "runs.jsonl"));
    EXPECT_TRUE(c.ok()) << c.status();
    std::map<std::string, RunRecord> by_key;
    for (const RunRecord& r : c.value_or(RunLogContents()).records) by_key[r.run.Key()] = r;
    return by_key;
  };
  const auto local = eval("in-process", {"--in-process"});
  const auto served = eval("served", {});
  ASSERT_EQ(local.size(), 8u);
  ASSERT_EQ(served.size(), 8u);
  for (const auto& [key, r] : local) {
    ASSERT_EQ(served.count(key), 1u) << key;
    const RunRecord& s = served.at(key);
    EXPECT_EQ(r.states_sha256.size(), 64u) << key;
    EXPECT_EQ(r.states_sha256, s.states_sha256) << key;
    EXPECT_EQ(r.cycle_steps, s.cycle_steps) << key;
    EXPECT_EQ(r.success, s.success) << key;
  }
  ASSERT_TRUE(calib::WriteCalibration(bundle->model_dir, calib::Calibration()).ok());
  const auto ungated = eval("ungated", {"--in-process"});
  int differ = 0;
  for (const auto& [key, r] : ungated) {
    if (r.run.translator == TranslatorKind::kV2t5) {
      differ += r.states_sha256 != local.at(key).states_sha256;
    } else {  // the gate touches V2T-ICON's states only
      EXPECT_EQ(r.states_sha256, local.at(key).states_sha256) << key;
    }
  }
  EXPECT_GE(differ, 1) << "the gate moved no V2T-ICON states: the test would not see it";
}

TEST(EvalEndToEnd, AServerRestartMidEvaluationLosesNothing) {
  RestartTheServerMidEvaluation(SIGTERM);
}

TEST(EvalEndToEnd, AServerKilledMidEvaluationLosesNothing) {
  RestartTheServerMidEvaluation(SIGKILL);
}

}  // namespace
}  // namespace vicx
