// Meta-World's own scene files, the benchmark behind --scene-dir: each one loads and its task's
// scripted expert solves it. They are read from Meta-World's assets beside the repository
// (../shared/metaworld-assets, or $VICX_METAWORLD_ASSETS); without them the tests are skipped.
#include <cstdlib>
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

class MetaWorldSceneTest : public ::testing::TestWithParam<std::string> {};

TEST_P(MetaWorldSceneTest, LoadsAndItsExpertSucceeds) {
  const std::string dir = MetaWorldAssetsDir();
  if (!PathExists(dir)) {
    GTEST_SKIP() << "Meta-World's assets are not at " << dir
                 << " (set VICX_METAWORLD_ASSETS to test them)";
  }
  EnvOptions o;
  o.task = GetParam();
  o.scene_dir = dir;
  o.embodiment = Embodiment::kMetaWorld;
  auto env = Env::Create(o);
  ASSERT_TRUE(env.ok()) << env.status();
  (*env)->Reset(0);  // the first seed of a collection
  StepResult r;
  do {
    r = (*env)->Step((*env)->ExpertAction());
  } while (!r.success && !r.truncated);
  EXPECT_TRUE(r.success) << GetParam() << ": the expert did not succeed in " << r.step << " steps";
}

INSTANTIATE_TEST_SUITE_P(Tasks, MetaWorldSceneTest, ::testing::ValuesIn(MetaWorldTaskNames()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           std::string name = p.param;
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

}  // namespace
}  // namespace vicx::sim
