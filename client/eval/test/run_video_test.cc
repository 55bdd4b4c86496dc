// The per-run MP4 of `vicx eval --videos`, recorded from a real closed-loop run.
#include "client/eval/run_video.h"

#include <gtest/gtest.h>

#include "client/loop/closed_loop.h"
#include "client/loop/oracle_planner.h"
#include "core/base/file_util.h"
#include "core/image/video.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

// The per-run video: one frame per executed env step, the plan beside the render, with the
// translated path (magenta) on both panels and the executed hand path (green) on the right one.
TEST(RunVideo, RecordsEveryStepWithBothPathsDrawn) {
  RenderedSimOptions so;
  so.task = "reach";
  so.render.width = so.render.height = 64;
  auto sim = MakeRenderedSim(so);
  ASSERT_TRUE(sim.ok()) << sim.status();
  OracleOptions oo;
  oo.render = so.render;
  auto planner = OraclePlanner::Create(oo);
  ASSERT_TRUE(planner.ok()) << planner.status();
  struct {
    RenderedSim sim;
    std::unique_ptr<OraclePlanner> planner;
  } s{std::move(*sim), std::move(*planner)};
  s.sim.env->Reset(3);
  const TranslateFn truth = [](const PlanVideo& p) -> absl::StatusOr<std::vector<RobotState>> {
    return p.true_states;
  };
  const std::string path = JoinPath(testing::ScratchDir(), "run.mp4");
  auto video = RunVideo::Open(path, *s.sim.env, *s.sim.renderer, "reach/canonical/true/3");
  ASSERT_TRUE(video.ok()) << video.status();
  ClosedLoopOptions o;
  o.budget = 2;
  o.observer = video->get();
  auto r = RunClosedLoop(*s.sim.env, *s.sim.renderer, *s.planner, truth, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(PathExists(path)) << "the file appears only when finished";
  ASSERT_TRUE((*video)->Finish().ok());
  EXPECT_EQ((*video)->frames(), r->steps);

  auto frames = ReadVideoFrames(path, 1000);
  ASSERT_TRUE(frames.ok()) << frames.status();
  ASSERT_EQ(int(frames->size()), r->steps);
  const Image& last = frames->back();
  ASSERT_EQ(last.width, 2 * 2 * 64);
  ASSERT_EQ(last.height, 2 * 64 + 24);
  // Count strongly magenta and green pixels per panel (MPEG-4 smears colours a little); the
  // scene itself has neither.
  const auto is_magenta = [](const uint8_t* p) { return p[0] > 170 && p[1] < 100 && p[2] > 170; };
  const auto is_green = [](const uint8_t* p) { return p[1] > 160 && p[0] < 110 && p[2] < 120; };
  Image plain;
  ASSERT_TRUE(s.sim.renderer->RenderRgb(s.sim.env->model(), s.sim.env->data(), &plain).ok());
  int plain_colored = 0;
  for (size_t i = 0; i < plain.pixels.size(); i += 3) {
    plain_colored += is_magenta(&plain.pixels[i]) || is_green(&plain.pixels[i]);
  }
  EXPECT_LT(plain_colored, 3);
  int magenta[2] = {0, 0}, green[2] = {0, 0};
  for (int y = 24; y < last.height; ++y) {
    for (int x = 0; x < last.width; ++x) {
      const uint8_t* p = last.row(y) + 3 * x;
      const int panel = x < last.width / 2 ? 0 : 1;
      magenta[panel] += is_magenta(p);
      green[panel] += is_green(p);
    }
  }
  EXPECT_GT(magenta[0], 20);
  EXPECT_GT(magenta[1], 20);
  EXPECT_GT(green[1], 20);
  EXPECT_LT(green[0], green[1] / 4) << "the executed path is drawn on the right panel only";

  // A path that cannot be written is an error at Open, naming it.
  auto bad = RunVideo::Open("/nonexistent-dir/run.mp4", *s.sim.env, *s.sim.renderer, "x");
  EXPECT_FALSE(bad.ok());
}

}  // namespace
}  // namespace vicx
