// Per-task checks against metaworld-facts.md: reset placement ranges and expert success.
#include <gtest/gtest.h>

#include "sim/env.h"
#include "sim/task_registry.h"
#include "sim/test/test_env.h"

namespace vicx::sim {
namespace {

struct Placement {
  const char* task;
  const char* body;  // Meta-World's name of the randomised body
  bool model_pos;    // placed through the model's body_pos (else: a free joint, read xpos)
  Vec3 lo, hi;
};

// The facts sheet's uniform ranges.
const Placement kPlacements[] = {
    {"reach", "obj", false, {-0.1, 0.6, 0.0}, {0.1, 0.7, 0.04}},
    {"drawer-open", "drawer", true, {-0.1, 0.9, 0}, {0.1, 0.9, 0}},
    {"drawer-close", "drawer", true, {-0.1, 0.9, 0}, {0.1, 0.9, 0}},
    {"basketball", "bsktball", false, {-0.1, 0.6, 0.0}, {0.1, 0.7, 0.05}},
    {"basketball", "basket_goal", true, {-0.1, 0.85, 0}, {0.1, 0.9, 0}},
    {"button-press", "box", true, {-0.1, 0.85, 0.115}, {0.1, 0.9, 0.115}},
    {"button-press-topdown", "box", true, {-0.1, 0.8, 0.115}, {0.1, 0.9, 0.115}},
    {"coffee-button", "coffee_machine", true, {-0.1, 0.8, 0}, {0.1, 0.9, 0}},
    {"door-close", "door", true, {0, 0.85, 0.15}, {0.1, 0.95, 0.15}},
    {"faucet-open", "faucetBase", true, {-0.05, 0.8, 0}, {0.05, 0.85, 0}},
    {"faucet-close", "faucetBase", true, {-0.1, 0.8, 0}, {0.1, 0.85, 0}},
    {"handle-press", "box", true, {-0.1, 0.8, 0}, {0.1, 0.9, 0}},
};

TEST(Tasks, RegistryMatchesThePaper) {
  EXPECT_EQ(TrainingTaskNames(), (std::vector<std::string>{"reach", "drawer-open", "basketball"}));
  EXPECT_EQ(EvaluationTaskNames(),
            (std::vector<std::string>{"drawer-open", "button-press", "button-press-topdown",
                                      "coffee-button", "door-close", "drawer-close", "faucet-close",
                                      "faucet-open", "handle-press"}));
  EXPECT_EQ(AllTaskNames().size(), 14u);
  EXPECT_EQ(AllTaskNames().back(), "gripper-sweep");
  for (const std::string& name : AllTaskNames()) EXPECT_EQ((*MakeTask(name))->info().name, name);
}

TEST(Tasks, ResetPlacesObjectsWithinTheirRanges) {
  for (const Placement& p : kPlacements) {
    auto env = MakeEnv(p.task);
    const int body = mj_name2id(env->model(), mjOBJ_BODY, p.body);
    ASSERT_GE(body, 0) << p.task << " has no body " << p.body;
    Vec3 seen_lo{1e9, 1e9, 1e9}, seen_hi{-1e9, -1e9, -1e9};
    for (uint64_t seed = 0; seed < 30; ++seed) {
      env->Reset(seed);
      const double* pos =
          p.model_pos ? env->model()->body_pos + 3 * body : env->data()->xpos + 3 * body;
      for (int k = 0; k < 3; ++k) {
        EXPECT_GE(pos[k], p.lo[k] - 1e-6)
            << p.task << " " << p.body << " axis " << k << " seed " << seed;
        EXPECT_LE(pos[k], p.hi[k] + 1e-6)
            << p.task << " " << p.body << " axis " << k << " seed " << seed;
        seen_lo[k] = std::min(seen_lo[k], pos[k]);
        seen_hi[k] = std::max(seen_hi[k], pos[k]);
      }
    }
    // The draws actually cover the x range (not a constant placement).
    EXPECT_GT(seen_hi[0] - seen_lo[0], 0.5 * (p.hi[0] - p.lo[0])) << p.task << " " << p.body;
  }
}

TEST(Tasks, ResetHoldsTheHandAtHandInit) {
  for (const std::string& task : AllTaskNames()) {
    auto env = MakeEnv(task);
    env->Reset(4);
    const Vec3 want = env->task().info().hand_init;
    EXPECT_LT(Dist(env->Hand(), want), 0.03) << task;
    EXPECT_FALSE(env->Success()) << task << " is already solved at reset";
  }
}

TEST(Tasks, SeparationConstraintsHold) {
  auto reach = MakeEnv("reach");
  auto basketball = MakeEnv("basketball");
  const int puck = mj_name2id(reach->model(), mjOBJ_BODY, "obj");
  const int goal = mj_name2id(reach->model(), mjOBJ_SITE, "goal");
  const int ball = mj_name2id(basketball->model(), mjOBJ_BODY, "bsktball");
  const int basket = mj_name2id(basketball->model(), mjOBJ_BODY, "basket_goal");
  for (uint64_t seed = 0; seed < 30; ++seed) {
    reach->Reset(seed);
    const double* p = reach->data()->xpos + 3 * puck;
    const double* g = reach->data()->site_xpos + 3 * goal;
    EXPECT_GE(std::hypot(p[0] - g[0], p[1] - g[1]), 0.15 - 1e-6);
    basketball->Reset(seed);
    const double* b = basketball->data()->xpos + 3 * ball;
    const double* h = basketball->model()->body_pos + 3 * basket;
    EXPECT_GE(std::hypot(b[0] - h[0], b[1] - h[1]), 0.15 - 1e-6);
  }
}

// The calibration sweep must reach the evaluation tasks' start poses the paper's split never
// visits (hand y 0.4 for the buttons and faucets, x -0.5 for door-close), from one seed to
// the next, and finish in a fixed number of steps.
TEST(Tasks, WorkspaceSweepCoversTheEvaluationWorkspace) {
  auto env = MakeEnv("workspace-sweep");
  Vec3 lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
  for (uint64_t seed = 0; seed < 12; ++seed) {
    env->Reset(seed);
    StepResult r;
    do {
      r = env->Step(env->ExpertAction());
      const Vec3 h = env->Hand();
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], h[k]);
        hi[k] = std::max(hi[k], h[k]);
      }
    } while (!r.success && !r.truncated);
    EXPECT_TRUE(r.success) << "seed " << seed;
    EXPECT_EQ(r.step, 160) << "seed " << seed;
  }
  EXPECT_LT(lo[0], -0.35);
  EXPECT_GT(hi[0], 0.2);
  EXPECT_LT(lo[1], 0.48);
  EXPECT_GT(hi[1], 0.85);
  EXPECT_LT(lo[2], 0.12);
  EXPECT_GT(hi[2], 0.38);
}

// gripper-sweep is workspace-sweep's motion with the fingers closed on some legs: the gripper
// head's data needs both openings at every pose.
TEST(Tasks, GripperSweepOpensAndClosesAlongTheSweepsPath) {
  auto sweep = MakeEnv("workspace-sweep");
  auto grip = MakeEnv("gripper-sweep");
  float min_open = 1, max_open = 0;
  for (uint64_t seed = 0; seed < 6; ++seed) {
    sweep->Reset(seed);
    grip->Reset(seed);
    const std::vector<double> a = sweep->task().params(), b = grip->task().params();
    ASSERT_EQ(b.size(), a.size() + 4);  // a gripper command per leg
    StepResult r;
    do {
      r = grip->Step(grip->ExpertAction());
      min_open = std::min(min_open, grip->State()[3]);
      max_open = std::max(max_open, grip->State()[3]);
    } while (!r.success && !r.truncated);
    EXPECT_TRUE(r.success) << "seed " << seed;
    EXPECT_EQ(r.step, 160) << "seed " << seed;
    auto task = MakeTask("gripper-sweep");
    ASSERT_TRUE(task.ok());
    EXPECT_TRUE((*task)->set_params(b).ok());
    EXPECT_EQ((*task)->params(), b);
    std::vector<double> bad = b;
    bad[12] = 0.5;  // a gripper command is +-1
    EXPECT_FALSE((*task)->set_params(bad).ok());
    bad.pop_back();
    EXPECT_FALSE((*task)->set_params(bad).ok());
  }
  EXPECT_LT(min_open, 0.4);
  EXPECT_GT(max_open, 0.95);
}

// The full 20-seed x 2-embodiment table is the benchmark's job (tests/bench/sim_bench); CI runs
// a handful of seeds per task and embodiment.
TEST(Tasks, ExpertsSucceedOnBothEmbodiments) {
  constexpr int kSeeds = 6;
  for (const std::string& task : AllTaskNames()) {
    for (Embodiment e : {Embodiment::kCanonical, Embodiment::kIndustrial}) {
      auto env = MakeEnv(task, e);
      int ok = 0;
      for (int seed = 0; seed < kSeeds; ++seed) {
        env->Reset(1000 + seed);
        StepResult r;
        do {
          r = env->Step(env->ExpertAction());
        } while (!r.success && !r.truncated);
        ok += r.success;
      }
      EXPECT_GE(ok, kSeeds - 1) << task << " on " << EmbodimentName(e) << ": " << ok << "/"
                                << kSeeds;
    }
  }
}

}  // namespace
}  // namespace vicx::sim
