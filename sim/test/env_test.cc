#include "sim/env.h"
#include "sim/test/test_env.h"

#include <gtest/gtest.h>

#include <cstring>

#include "absl/strings/str_cat.h"
#include "sim/task_registry.h"

namespace vicx::sim {
namespace {

// Runs the expert for `steps` and returns the concatenated qpos after each step.
std::vector<double> Rollout(Env& env, int steps) {
  std::vector<double> out;
  for (int i = 0; i < steps; ++i) {
    env.Step(env.ExpertAction());
    out.insert(out.end(), env.data()->qpos, env.data()->qpos + env.model()->nq);
  }
  return out;
}

bool BitIdentical(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(Env, SameSeedIsBitIdentical) {
  for (const char* task : {"reach", "drawer-open", "basketball"}) {
    auto a = MakeEnv(task), b = MakeEnv(task);
    a->Reset(17);
    b->Reset(17);
    EXPECT_TRUE(BitIdentical(Rollout(*a, 60), Rollout(*b, 60))) << task;
    // Resetting the same env again reproduces the rollout too.
    a->Reset(17);
    auto again = Rollout(*a, 60);
    b->Reset(17);
    EXPECT_TRUE(BitIdentical(again, Rollout(*b, 60))) << task;
  }
}

TEST(Env, ResetDoesNotDependOnThePreviousEpisode) {
  // Collection workers and resumed runs reset an env after arbitrary other episodes.
  for (const std::string& task : AllTaskNames()) {
    auto used = MakeEnv(task), fresh = MakeEnv(task);
    used->Reset(3);
    Rollout(*used, 40);
    used->Reset(8);
    fresh->Reset(8);
    EXPECT_TRUE(BitIdentical(Rollout(*used, 40), Rollout(*fresh, 40))) << task;
  }
}

TEST(Env, DifferentSeedsDiffer) {
  auto a = MakeEnv("reach"), b = MakeEnv("reach");
  a->Reset(1);
  b->Reset(2);
  EXPECT_FALSE(BitIdentical(Rollout(*a, 5), Rollout(*b, 5)));
}

TEST(Env, EmbodimentsShareThePhysics) {
  for (const char* task : {"reach", "drawer-open"}) {
    auto c = MakeEnv(task, Embodiment::kCanonical), i = MakeEnv(task, Embodiment::kIndustrial);
    c->Reset(5);
    i->Reset(5);
    for (int s = 0; s < 80; ++s) {
      c->Step(c->ExpertAction());
      i->Step(i->ExpertAction());
      const RobotState a = c->State(), b = i->State();
      for (int k = 0; k < 4; ++k) ASSERT_NEAR(a[k], b[k], 1e-9) << task << " step " << s;
    }
  }
}

TEST(Env, ActionIsClippedAndScaled) {
  auto env = MakeEnv("reach");
  env->Reset(0);
  const int mocap = env->model()->body_mocapid[mj_name2id(env->model(), mjOBJ_BODY, "mocap")];
  const double* mp = env->data()->mocap_pos + 3 * mocap;
  const Vec3 before = {mp[0], mp[1], mp[2]};
  env->Step({5.0, -3.0, 0.5, 7.0});  // clipped to (1, -1, 0.5, 1)
  EXPECT_DOUBLE_EQ(mp[0], before[0] + 0.01);
  EXPECT_DOUBLE_EQ(mp[1], before[1] - 0.01);
  EXPECT_DOUBLE_EQ(mp[2], before[2] + 0.005);
  EXPECT_EQ(env->data()->ctrl[0], 1.0);
  EXPECT_EQ(env->data()->ctrl[1], -1.0);
  env->Step({std::nan(""), 0, 0, 0});  // NaN counts as no motion
  EXPECT_DOUBLE_EQ(mp[0], before[0] + 0.01);
  env->Step({-INFINITY, 0, 0, 0});  // -inf clips to -1
  EXPECT_DOUBLE_EQ(mp[0], before[0]);
  // Mocap is clipped to the hand bounds (x high 0.5) and integrates from itself.
  for (int i = 0; i < 80; ++i) env->Step({1, 0, 0, 0});
  EXPECT_DOUBLE_EQ(mp[0], 0.5);
  EXPECT_NEAR(env->Hand()[0], 0.5, 0.02);
  EXPECT_EQ(env->step(), 83);
}

TEST(Env, EpisodeIsCappedAt500Steps) {
  auto env = MakeEnv("reach");
  env->Reset(0);
  StepResult r;
  for (int i = 0; i < kMaxEpisodeSteps; ++i) r = env->Step({0, 0, 0, 0});
  EXPECT_TRUE(r.truncated);
  EXPECT_EQ(r.step, 500);
}

TEST(Env, StateIsHandPositionAndGripperOpening) {
  auto env = MakeEnv("reach");
  env->Reset(0);
  const int hand = mj_name2id(env->model(), mjOBJ_BODY, "hand");
  RobotState s = env->State();
  for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(s[k], float(env->data()->xpos[3 * hand + k]));
  EXPECT_NEAR(s[3], 1.0, 0.01);  // open after reset
  // After reset the hand sits at hand_init, the TCP about 4.5 cm below it.
  EXPECT_NEAR(s[0], 0.0, 0.02);
  EXPECT_NEAR(s[1], 0.6, 0.02);
  EXPECT_NEAR(s[2], 0.2, 0.02);
  EXPECT_NEAR(env->Hand()[2] - env->Tcp()[2], 0.045, 0.005);
  // An empty closed grasp reads about 0.28-0.30, reached in about 15 steps.
  for (int i = 0; i < 15; ++i) env->Step({0, 0, 0, 1});
  EXPECT_NEAR(env->State()[3], 0.3, 0.03);
  const int r = mj_name2id(env->model(), mjOBJ_BODY, "rightclaw");
  const int l = mj_name2id(env->model(), mjOBJ_BODY, "leftclaw");
  const double* pr = env->data()->xpos + 3 * r;
  const double* pl = env->data()->xpos + 3 * l;
  const double dist =
      std::sqrt((pr[0] - pl[0]) * (pr[0] - pl[0]) + (pr[1] - pl[1]) * (pr[1] - pl[1]) +
                (pr[2] - pl[2]) * (pr[2] - pl[2]));
  EXPECT_FLOAT_EQ(env->State()[3], float(std::clamp(dist / 0.1, 0.0, 1.0)));
}

TEST(Env, SnapshotRestoreContinuesBitIdentically) {
  for (const std::string& task : AllTaskNames()) {
    auto env = MakeEnv(task);
    env->Reset(3);
    Rollout(*env, 20);
    const Snapshot snap = env->Save();
    const auto expected = Rollout(*env, 30);
    // Same env, and a fresh env of the same task reset with another seed.
    ASSERT_TRUE(env->Restore(snap).ok());
    EXPECT_TRUE(BitIdentical(Rollout(*env, 30), expected)) << task;
    auto other = MakeEnv(task);
    other->Reset(99);
    ASSERT_TRUE(other->Restore(snap).ok());
    EXPECT_EQ(other->step(), 20);
    EXPECT_TRUE(BitIdentical(Rollout(*other, 30), expected)) << task;
  }
}

TEST(Env, MismatchedSnapshotIsRefusedAndChangesNothing) {
  auto reach = MakeEnv("reach"), drawer = MakeEnv("drawer-open");
  reach->Reset(1);
  drawer->Reset(1);
  const RobotState before = drawer->State();
  EXPECT_EQ(drawer->Restore(reach->Save()).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(drawer->State(), before);
  // Right sizes, bad task parameters: refused before anything is written.
  Snapshot bad = drawer->Save();
  for (double& q : bad.qpos) q += 0.1;
  bad.task_params.push_back(1.0);
  EXPECT_FALSE(drawer->Restore(bad).ok());
  EXPECT_EQ(drawer->State(), before);
}

TEST(Env, BadOptionsAreClearErrors) {
  EnvOptions o;
  o.task = "no-such-task";
  auto e = Env::Create(o);
  EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(e.status().message().find("unknown task 'no-such-task'"), absl::string_view::npos);
  o.task = "reach";
  o.scene_dir = "/nonexistent-metaworld";
  o.embodiment = Embodiment::kMetaWorld;
  e = Env::Create(o);
  EXPECT_EQ(e.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(e.status().message().find("sawyer_reach_v3.xml"), absl::string_view::npos);
  EXPECT_FALSE(ParseEmbodiment("purple").ok());
  o.task = "sweep-soccer-into-hole";  // our own scene: no Meta-World file to load
  o.scene_dir = "/tmp";
  e = Env::Create(o);
  EXPECT_NE(e.status().message().find("our own scene, with no Meta-World file"),
            absl::string_view::npos);
  o.task = "reach";
  for (Embodiment ours : {Embodiment::kCanonical, Embodiment::kIndustrial}) {
    o.embodiment = ours;  // drawn in our scenes only: refused, not ignored
    e = Env::Create(o);
    EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(e.status().message().find(absl::StrCat("--embodiment: '", EmbodimentName(ours))),
              absl::string_view::npos)
        << e.status();
  }
  o.scene_dir.clear();
  o.embodiment = Embodiment::kMetaWorld;  // Meta-World's arm exists only in its own files
  e = Env::Create(o);
  EXPECT_NE(e.status().message().find("give --scene-dir"), absl::string_view::npos) << e.status();
}

TEST(Env, AnEmptyEmbodimentFlagMeansTheScenesOwnArm) {
  EXPECT_EQ(*ResolveEmbodiment("", false, "--embodiment"), Embodiment::kCanonical);
  EXPECT_EQ(*ResolveEmbodiment("", true, "--embodiment"), Embodiment::kMetaWorld);
  EXPECT_EQ(*ResolveEmbodiment("industrial", false, "--embodiment"), Embodiment::kIndustrial);
  EXPECT_EQ(*ParseEmbodiment(EmbodimentName(Embodiment::kMetaWorld)), Embodiment::kMetaWorld);
  auto bad = ResolveEmbodiment("canonical", true, "--embodiments");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("--embodiments: 'canonical'"), absl::string_view::npos);
  bad = ResolveEmbodiment("purple", false, "--embodiment");
  EXPECT_NE(bad.status().message().find("--embodiment: unknown embodiment 'purple'"),
            absl::string_view::npos);
}

TEST(Env, LoadsMjcfFromStringWithClearErrors) {
  auto bad = LoadModelFromString("<mujoco><worldbody><geom type='sphere'/></worldbody>");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vicx::sim
