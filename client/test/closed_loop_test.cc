// Algorithm 2 in process with the oracle planner: the real simulator and renderer.
#include "client/closed_loop.h"

#include <gtest/gtest.h>

namespace vicx {
namespace {

struct PlannedSim {
  RenderedSim sim;
  std::unique_ptr<OraclePlanner> planner;
};

PlannedSim Make(const std::string& task) {
  RenderedSimOptions o;
  o.task = task;
  o.render.width = o.render.height = 64;  // the planner's frames are not read by these tests
  PlannedSim s;
  auto sim = MakeRenderedSim(o);
  EXPECT_TRUE(sim.ok()) << sim.status();
  s.sim = std::move(*sim);
  auto p = OraclePlanner::Create(o);
  EXPECT_TRUE(p.ok()) << p.status();
  s.planner = std::move(*p);
  return s;
}

TEST(OraclePlanner, PlansTheExpertFromTheSnapshotWithoutMovingTheCaller) {
  PlannedSim s = Make("reach");
  s.sim.env->Reset(7);
  const RobotState before = s.sim.env->State();
  auto plan = s.planner->Plan(s.sim.env->Save(), 20);
  ASSERT_TRUE(plan.ok()) << plan.status();
  ASSERT_EQ(plan->frames.size(), plan->true_states.size());
  EXPECT_EQ(plan->frames.size(), 21u);
  EXPECT_EQ(plan->frames[0].width, 64);
  EXPECT_EQ(plan->true_states[0], before);  // frame 0 is where the caller is
  EXPECT_NE(plan->true_states.back(), before);
  EXPECT_EQ(s.sim.env->State(), before);  // the caller's scene is untouched
  EXPECT_EQ(s.sim.env->step(), 0);
  // Same snapshot, same plan.
  auto again = s.planner->Plan(s.sim.env->Save(), 20);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->true_states, plan->true_states);
  EXPECT_FALSE(s.planner->Plan(s.sim.env->Save(), 0).ok());
}

TEST(ClosedLoop, TrueStatesSolveTheTaskAndAStillPlanSpendsTheBudget) {
  PlannedSim s = Make("reach");
  s.sim.env->Reset(3);
  const TranslateFn truth = [](const PlanVideo& p) -> absl::StatusOr<std::vector<RobotState>> {
    return p.true_states;
  };
  ClosedLoopOptions o;
  o.budget = 4;
  auto r = RunClosedLoop(*s.sim.env, *s.planner, truth, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->success);
  EXPECT_GE(r->cycles, 1);
  EXPECT_LE(r->cycles, 2);

  s.sim.env->Reset(3);
  const TranslateFn still = [](const PlanVideo& p) -> absl::StatusOr<std::vector<RobotState>> {
    return std::vector<RobotState>(p.frames.size(), p.true_states[0]);
  };
  auto none = RunClosedLoop(*s.sim.env, *s.planner, still, o);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->success);
  EXPECT_EQ(none->cycles, 4);

  const TranslateFn wrong_length = [](const PlanVideo&) -> absl::StatusOr<std::vector<RobotState>> {
    return std::vector<RobotState>(1);
  };
  EXPECT_FALSE(RunClosedLoop(*s.sim.env, *s.planner, wrong_length, o).ok());
  o.budget = 0;
  EXPECT_FALSE(RunClosedLoop(*s.sim.env, *s.planner, truth, o).ok());
}

}  // namespace
}  // namespace vicx
