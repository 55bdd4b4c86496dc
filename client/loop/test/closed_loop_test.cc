// Algorithm 2 in process with the oracle planner: the real simulator and renderer.
#include "client/loop/closed_loop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "client/loop/oracle_planner.h"
#include "core/base/file_util.h"
#include "core/testing/metaworld_assets.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

struct PlannedSim {
  RenderedSim sim;
  std::unique_ptr<OraclePlanner> planner;
};

PlannedSim Make(const std::string& task, const std::string& profile = "clean") {
  RenderedSimOptions o;
  o.task = task;
  o.render.width = o.render.height = 64;  // small: these tests read states, not pixels
  PlannedSim s;
  auto sim = MakeRenderedSim(o);
  EXPECT_TRUE(sim.ok()) << sim.status();
  s.sim = std::move(*sim);
  OracleOptions oo;
  oo.render = o.render;
  oo.profile = *NamedProfile(profile);
  auto p = OraclePlanner::Create(oo);
  EXPECT_TRUE(p.ok()) << p.status();
  s.planner = std::move(*p);
  return s;
}

PlanRequest RequestFrom(const sim::Env& env, const sim::Snapshot& snap, int frames, uint64_t seed,
                        int cycle) {
  PlanRequest r;
  r.snapshot = &snap;
  r.task = env.options().task;
  r.embodiment = env.options().embodiment;
  r.num_frames = frames;
  r.seed = seed;
  r.cycle = cycle;
  return r;
}

TEST(OraclePlanner, PlansTheExpertFromTheSnapshotWithoutMovingTheCaller) {
  PlannedSim s = Make("reach");
  s.sim.env->Reset(7);
  const RobotState before = s.sim.env->State();
  const sim::Snapshot snap = s.sim.env->Save();
  auto plan = s.planner->Plan(RequestFrom(*s.sim.env, snap, 21, 7, 1));
  ASSERT_TRUE(plan.ok()) << plan.status();
  ASSERT_EQ(plan->frames.size(), plan->true_states.size());
  EXPECT_EQ(plan->frames.size(), 21u);
  EXPECT_TRUE(plan->arm_only);
  EXPECT_EQ(plan->frames[0].width, 64);
  EXPECT_EQ(plan->true_states[0], before);  // frame 0 is where the caller is
  EXPECT_NE(plan->true_states.back(), before);
  EXPECT_EQ(s.sim.env->State(), before);  // the caller's scene is untouched
  EXPECT_EQ(s.sim.env->step(), 0);
  // The clean plan is the expert's own rollout.
  sim::Env& env = *s.sim.env;
  for (int i = 1; i < 21; ++i) {
    env.Step(env.ExpertAction());
    EXPECT_EQ(plan->true_states[size_t(i)], env.State()) << i;
  }
  PlanRequest bad = RequestFrom(env, snap, 1, 7, 1);
  EXPECT_EQ(s.planner->Plan(bad).status().code(), absl::StatusCode::kInvalidArgument);
  bad = RequestFrom(env, snap, 21, 7, 1);
  bad.snapshot = nullptr;
  EXPECT_FALSE(s.planner->Plan(bad).ok());
  bad = RequestFrom(env, snap, 21, 7, 1);
  bad.task = "no-such-task";
  EXPECT_FALSE(s.planner->Plan(bad).ok());
}

TEST(OraclePlanner, ARequestWithoutAnArmGetsItsScenesOwn) {
  const std::string dir = testing::MetaWorldAssetsDir();
  if (!PathExists(dir)) GTEST_SKIP() << "Meta-World's assets are not at " << dir;
  RenderedSimOptions o;
  o.task = "reach";
  o.embodiment = sim::Embodiment::kMetaWorld;
  o.scene_dir = dir;
  o.render.width = o.render.height = 64;
  auto sim = MakeRenderedSim(o);
  ASSERT_TRUE(sim.ok()) << sim.status();
  OracleOptions oo;
  oo.render = o.render;
  oo.scene_dir = dir;
  oo.profile = *NamedProfile("clean");
  auto planner = OraclePlanner::Create(oo);
  ASSERT_TRUE(planner.ok()) << planner.status();
  sim->env->Reset(3);
  const sim::Snapshot snap = sim->env->Save();
  PlanRequest r = RequestFrom(*sim->env, snap, 6, 3, 1);
  r.embodiment.reset();  // e.g. an HTTP caller that leaves it out
  auto plan = (*planner)->Plan(r);
  ASSERT_TRUE(plan.ok()) << plan.status();
  EXPECT_EQ(plan->true_states[0], sim->env->State());
  // Our arm in their scenes is refused, naming the mismatch.
  r.embodiment = sim::Embodiment::kCanonical;
  EXPECT_FALSE((*planner)->Plan(r).ok());
}

TEST(OraclePlanner, GenerativePlansAreReproduciblePerSeedAndCycleAndDiffer) {
  PlannedSim a = Make("button-press-topdown", "generative");
  PlannedSim b = Make("button-press-topdown", "generative");
  a.sim.env->Reset(11);
  const sim::Snapshot snap = a.sim.env->Save();
  auto p1 = a.planner->Plan(RequestFrom(*a.sim.env, snap, 41, 11, 1));
  auto p2 = b.planner->Plan(RequestFrom(*a.sim.env, snap, 41, 11, 1));
  ASSERT_TRUE(p1.ok() && p2.ok());
  EXPECT_EQ(p1->true_states, p2->true_states);
  ASSERT_EQ(p1->frames.size(), p2->frames.size());
  for (size_t i = 0; i < p1->frames.size(); ++i) {
    EXPECT_EQ(p1->frames[i].pixels, p2->frames[i].pixels) << i;
  }
  // Other cycles of the same run draw other degradations: some plans differ from cycle 1's.
  int differ = 0;
  for (int c = 2; c <= 6; ++c) {
    auto pc = a.planner->Plan(RequestFrom(*a.sim.env, snap, 41, 11, c));
    ASSERT_TRUE(pc.ok());
    differ += pc->true_states != p1->true_states;
  }
  EXPECT_GE(differ, 3);
}

// Arm-only plans carry the masks that cut them out, moved with each frame's jitter: a model
// whose encoder reads masks gets them with the frames (and never a brightness threshold).
TEST(OraclePlanner, ArmOnlyPlansCarryTheirMasksAlignedWithTheDegradedFrames) {
  PlannedSim s = Make("button-press-topdown", "generative");
  s.sim.env->Reset(5);
  const sim::Snapshot snap = s.sim.env->Save();
  auto plan = s.planner->Plan(RequestFrom(*s.sim.env, snap, 21, 5, 1));
  ASSERT_TRUE(plan.ok()) << plan.status();
  ASSERT_TRUE(plan->arm_only);
  ASSERT_EQ(plan->masks.size(), plan->frames.size());
  for (size_t i = 0; i < plan->frames.size(); ++i) {
    const Image& f = plan->frames[i];
    const Image& m = plan->masks[i];
    ASSERT_EQ(m.channels, 1);
    ASSERT_EQ(m.width, f.width);
    ASSERT_EQ(m.height, f.height);
    // The arm's lit pixels lie inside its mask (blur and jitter move edges by a pixel or two).
    int lit = 0, lit_in_mask = 0, in_mask = 0;
    for (size_t p = 0; p < m.pixels.size(); ++p) {
      const uint8_t* px = &f.pixels[3 * p];
      const bool bright = std::max({px[0], px[1], px[2]}) > 80;
      in_mask += m.pixels[p] != 0;
      lit += bright;
      lit_in_mask += bright && m.pixels[p] != 0;
    }
    EXPECT_GT(in_mask, 20) << "frame " << i;
    EXPECT_GT(lit, 10) << "frame " << i;
    EXPECT_GE(lit_in_mask, 0.8 * lit) << "frame " << i;
  }
}

TEST(OraclePlanner, PlanErrorsDisplaceTheMotionAndSpeedResamplesIt) {
  PlannedSim clean = Make("reach");
  clean.sim.env->Reset(2);
  const sim::Snapshot snap = clean.sim.env->Save();
  auto base = clean.planner->Plan(RequestFrom(*clean.sim.env, snap, 31, 2, 1));
  ASSERT_TRUE(base.ok());

  OracleOptions o;
  o.render.width = o.render.height = 64;
  o.profile = *NamedProfile("clean");
  o.profile.target_error_prob = 1;
  o.profile.target_error_min_m = o.profile.target_error_max_m = 0.05;
  o.profile.target_error_ramp_steps = 10;
  auto shifted = OraclePlanner::Create(o);
  ASSERT_TRUE(shifted.ok());
  auto err = (*shifted)->Plan(RequestFrom(*clean.sim.env, snap, 31, 2, 1));
  ASSERT_TRUE(err.ok());
  EXPECT_EQ(err->true_states[0], base->true_states[0]);  // starts where the robot is
  const size_t n = std::min(err->true_states.size(), base->true_states.size()) - 1;
  const double dx = err->true_states[n][0] - base->true_states[n][0];
  const double dy = err->true_states[n][1] - base->true_states[n][1];
  EXPECT_NEAR(std::hypot(dx, dy), 0.05, 0.015);  // the whole motion, displaced

  o.profile = *NamedProfile("clean");
  o.profile.speed_min = o.profile.speed_max = 2.0;
  auto fast = OraclePlanner::Create(o);
  ASSERT_TRUE(fast.ok());
  auto f = (*fast)->Plan(RequestFrom(*clean.sim.env, snap, 11, 2, 1));
  ASSERT_TRUE(f.ok());
  ASSERT_GE(f->true_states.size(), 6u);
  for (size_t i = 1; i < 6; ++i) EXPECT_EQ(f->true_states[i], base->true_states[2 * i]) << i;

  o.profile.speed_max = 5;  // out of range: refused with the flag's name
  auto st = OraclePlanner::Create(o).status();
  EXPECT_NE(st.message().find("--speed-max"), absl::string_view::npos) << st;
}

TEST(ClosedLoop, TrueStatesSolveTheTaskAndAStillPlanSpendsTheBudget) {
  PlannedSim s = Make("reach");
  s.sim.env->Reset(3);
  const TranslateFn truth = [](const PlanVideo& p) -> absl::StatusOr<std::vector<RobotState>> {
    return p.true_states;
  };
  ClosedLoopOptions o;
  o.budget = 4;
  auto r = RunClosedLoop(*s.sim.env, *s.sim.renderer, *s.planner, truth, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->success);
  EXPECT_GE(r->cycles, 1);
  EXPECT_LE(r->cycles, 2);
  EXPECT_EQ(int(r->per_cycle.size()), r->cycles);

  s.sim.env->Reset(3);
  const TranslateFn still = [](const PlanVideo& p) -> absl::StatusOr<std::vector<RobotState>> {
    return std::vector<RobotState>(p.frames.size(), p.true_states[0]);
  };
  auto none = RunClosedLoop(*s.sim.env, *s.sim.renderer, *s.planner, still, o);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->success);
  EXPECT_EQ(none->cycles, 4);

  const TranslateFn wrong_length = [](const PlanVideo&) -> absl::StatusOr<std::vector<RobotState>> {
    return std::vector<RobotState>(1);
  };
  EXPECT_FALSE(RunClosedLoop(*s.sim.env, *s.sim.renderer, *s.planner, wrong_length, o).ok());
  o.budget = 0;
  EXPECT_FALSE(RunClosedLoop(*s.sim.env, *s.sim.renderer, *s.planner, truth, o).ok());
}

TEST(ClosedLoop, OpenLoopExecutesOneExternalPlan) {
  PlannedSim s = Make("reach");
  s.sim.env->Reset(4);
  const sim::Snapshot snap = s.sim.env->Save();
  auto plan = s.planner->Plan(RequestFrom(*s.sim.env, snap, 200, 4, 1));
  ASSERT_TRUE(plan.ok());
  const TranslateFn truth = [](const PlanVideo& p) -> absl::StatusOr<std::vector<RobotState>> {
    return p.true_states;
  };
  auto r = RunOpenLoop(*s.sim.env, *plan, truth, sim::TrackerOptions());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->success);
  EXPECT_EQ(r->cycles, 0);
  EXPECT_FALSE(RunOpenLoop(*s.sim.env, PlanVideo(), truth, sim::TrackerOptions()).ok());
}

}  // namespace
}  // namespace vicx

namespace vicx {
namespace {

// vicx eval starts vicx-videogen with DegradationFlags::ToArgs: the flags must resolve back to
// the same profile.
TEST(DegradationFlags, ToArgsResolvesToTheSameProfile) {
  DegradationProfile p = *NamedProfile("generative");
  p.speed_max = 1.5;
  p.target_error_ramp_steps = 7;
  std::vector<std::string> args = DegradationFlags::ToArgs(p);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  FlagSet f("test", "");
  DegradationFlags flags;
  flags.Register(f);
  ASSERT_TRUE(f.Parse(int(argv.size()), argv.data()).ok());
  auto q = flags.Resolve();
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(DegradationFlags::ToArgs(*q), DegradationFlags::ToArgs(p));
  EXPECT_EQ(q->speed_max, 1.5);
  EXPECT_EQ(q->target_error_ramp_steps, 7);
}

}  // namespace
}  // namespace vicx
