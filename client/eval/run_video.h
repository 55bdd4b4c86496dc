// The per-run MP4 of `vicx eval --videos`: what a closed-loop run was told and what it did.
//
// Each frame puts the plan video of the current cycle (left, at the waypoint being tracked)
// beside the simulator's render after that env step (right), both enlarged 2x. Drawn over them:
// the translated state trajectory of the cycle (the hand path the plan was turned into,
// magenta, with the current waypoint as a dot) and, on the right, the hand's executed path of the
// whole run so far (green). A header names the run, the cycle and the step. It is for looking at
// failures (a plan that points the wrong way, a translation that drifts, tracking that lags),
// never for data. Rendering costs one extra RGB pass a step, so it is off by default.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/loop/closed_loop.h"
#include "core/image/video.h"
#include "sim/env.h"
#include "sim/renderer.h"

namespace vicx {

class RunVideo : public RunObserver {
 public:
  // Streams to `path` (which appears only when Finish() succeeds). `env` and `renderer` are the
  // run's own and must outlive this object.
  static absl::StatusOr<std::unique_ptr<RunVideo>> Open(const std::string& path, sim::Env& env,
                                                        sim::Renderer& renderer, std::string title,
                                                        double fps = 20);

  void OnPlan(int cycle, const PlanVideo& plan, const std::vector<RobotState>& states) override;
  void OnStep(size_t waypoint) override;
  // The first error any step met, else closes the file under its name.
  absl::Status Finish();
  int frames() const { return frames_; }

 private:
  RunVideo(sim::Env& env, sim::Renderer& renderer) : env_(env), renderer_(renderer) {}
  absl::Status WriteFrame(size_t waypoint);

  sim::Env& env_;
  sim::Renderer& renderer_;
  std::unique_ptr<Mp4Writer> writer_;
  std::string title_;
  int cycle_ = 0;
  std::vector<Image> plan_frames_;
  std::vector<std::array<double, 2>> planned_px_;   // this cycle's translated hand path
  std::vector<std::array<double, 2>> executed_px_;  // the whole run's hand path
  Image rgb_;
  int frames_ = 0;
  absl::Status status_;
};

}  // namespace vicx
