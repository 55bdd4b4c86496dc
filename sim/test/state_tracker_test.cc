#include "sim/state_tracker.h"

#include <gtest/gtest.h>

#include "sim/test/test_env.h"

namespace vicx::sim {
namespace {

TEST(StateTracker, ReplayingTheExpertsStatesSucceeds) {
  for (const char* task : {"reach", "drawer-open", "basketball", "button-press-topdown"}) {
    auto env = MakeEnv(task);
    ASSERT_NE(env, nullptr);
    env->Reset(3);
    const Snapshot start = env->Save();
    const std::vector<RobotState> plan = RecordExpertStates(*env);
    ASSERT_TRUE(env->succeeded()) << task;
    ASSERT_TRUE(env->Restore(start).ok());
    ASSERT_FALSE(env->succeeded());
    const TrackResult r = TrackStates(*env, plan, TrackerOptions{});
    EXPECT_TRUE(r.success) << task;
    EXPECT_TRUE(env->succeeded()) << task;
    EXPECT_GT(r.steps, 0);
    EXPECT_LT(r.mean_error_m, 0.02) << task;
  }
}

TEST(StateTracker, StandingStillDoesNotSolveTheTask) {
  auto env = MakeEnv("reach");
  ASSERT_NE(env, nullptr);
  env->Reset(5);
  const std::vector<RobotState> plan(30, env->State());
  const TrackerOptions o;
  const TrackResult r = TrackStates(*env, plan, o);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.waypoints, 29);
  EXPECT_LE(r.steps, 29 * o.steps_per_waypoint + o.final_hold_steps);
  EXPECT_LT(r.mean_error_m, 0.01);
}

TEST(StateTracker, TheGripperFollowsThePlannedOpening) {
  auto env = MakeEnv("reach");
  ASSERT_NE(env, nullptr);
  env->Reset(1);
  const RobotState s0 = env->State();
  std::vector<RobotState> plan(40, s0);
  for (size_t i = 10; i < plan.size(); ++i) plan[i][3] = 0.0f;  // closed from waypoint 10 on
  TrackStates(*env, plan, TrackerOptions{});
  EXPECT_LT(env->State()[3], s0[3] - 0.2f) << "opening " << env->State()[3] << " from " << s0[3];
}

// A plan that ends moving is pushed on past its end along that motion; one that ends at rest
// is not (StandingStillDoesNotSolveTheTask).
TEST(StateTracker, TheLastWaypointIsPushedOnAlongThePlansMotion) {
  for (const double push : {0.0, 0.02}) {
    auto env = MakeEnv("reach");
    ASSERT_NE(env, nullptr);
    env->Reset(2);
    std::vector<RobotState> plan{env->State()};
    for (int i = 1; i <= 10; ++i) {
      RobotState s = plan[0];
      s[0] += 0.005f * float(i);  // 5 cm along +x
      plan.push_back(s);
    }
    TrackerOptions o;
    o.final_push_m = push;
    const TrackResult r = TrackStates(*env, plan, o);
    ASSERT_FALSE(r.success) << "the plan happened to reach the goal";
    const Vec3 hand = env->Hand();
    const double past = hand[0] - double(plan.back()[0]);
    EXPECT_NEAR(past, push, 0.006) << "push " << push;
    EXPECT_NEAR(hand[1], plan.back()[1], 0.006);
  }
}

TEST(StateTracker, APlanWithoutWaypointsDoesNothing) {
  auto env = MakeEnv("reach");
  ASSERT_NE(env, nullptr);
  env->Reset(0);
  EXPECT_EQ(TrackStates(*env, {}, TrackerOptions{}).steps, 0);
  EXPECT_EQ(TrackStates(*env, {env->State()}, TrackerOptions{}).steps, 0);
  EXPECT_EQ(env->step(), 0);
}

}  // namespace
}  // namespace vicx::sim
