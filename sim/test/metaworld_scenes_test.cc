// Meta-World's own scene files, the benchmark behind --scene-dir: each one loads and its task's
// scripted expert solves it. They are read from Meta-World's assets beside the repository
// (../shared/metaworld-assets, or $VICX_METAWORLD_ASSETS); without them the tests are skipped.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/base/file_util.h"
#include "core/testing/metaworld_assets.h"
#include "sim/env.h"
#include "sim/task_registry.h"

namespace vicx::sim {
namespace {

using vicx::testing::MetaWorldAssetsDir;

TEST(MetaWorldScenes, ElevenTasksAndTheTwoSweepsHaveThem) {
  EXPECT_EQ(MetaWorldTaskNames().size(), 13u);
}

// Runs `task`'s expert on Meta-World's scene from `seed` until success or the step cap.
void ExpectExpertSucceeds(const std::string& task, uint64_t seed) {
  const std::string dir = MetaWorldAssetsDir();
  if (!PathExists(dir)) {
    GTEST_SKIP() << "Meta-World's assets are not at " << dir
                 << " (set VICX_METAWORLD_ASSETS to test them)";
  }
  EnvOptions o;
  o.task = task;
  o.scene_dir = dir;
  o.embodiment = Embodiment::kMetaWorld;
  auto env = Env::Create(o);
  ASSERT_TRUE(env.ok()) << env.status();
  (*env)->Reset(seed);
  StepResult r;
  do {
    r = (*env)->Step((*env)->ExpertAction());
  } while (!r.success && !r.truncated);
  EXPECT_TRUE(r.success) << task << ", seed " << seed << ": the expert did not succeed in "
                         << r.step << " steps";
}

class MetaWorldSceneTest : public ::testing::TestWithParam<std::string> {};

TEST_P(MetaWorldSceneTest, LoadsAndItsExpertSucceeds) {
  ExpectExpertSucceeds(GetParam(), 0);  // the first seed of a collection
}

// On seed 6 the ball lies under the start and the fingers close on top of it; the expert
// opens them, climbs back and grasps again.
TEST(MetaWorldScenes, BasketballRegraspsAGraspThatClosedAboveTheBall) {
  ExpectExpertSucceeds("basketball", 6);
}

INSTANTIATE_TEST_SUITE_P(Tasks, MetaWorldSceneTest, ::testing::ValuesIn(MetaWorldTaskNames()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           std::string name = p.param;
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

}  // namespace
}  // namespace vicx::sim
