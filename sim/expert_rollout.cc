#include "sim/expert_rollout.h"

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace vicx {

absl::StatusOr<RenderedSim> MakeRenderedSim(const RenderedSimOptions& o) {
  sim::EnvOptions eo;
  eo.task = o.task;
  eo.embodiment = o.embodiment;
  eo.scene_dir = o.scene_dir;
  // The offscreen buffer must cover the render size; never smaller than MuJoCo's default.
  eo.offwidth = std::max(o.render.width, 640);
  eo.offheight = std::max(o.render.height, 480);
  RenderedSim out;
  VICX_ASSIGN_OR_RETURN(out.env, sim::Env::Create(eo));
  VICX_ASSIGN_OR_RETURN(out.renderer, sim::Renderer::Create(out.env->model(), o.render));
  return out;
}

absl::StatusOr<CameraMatrix> DatasetCamera(const DatasetManifest& manifest) {
  RenderedSimOptions so;
  so.task = "reach";  // any scene: the cameras are the same in all of them
  so.render.width = manifest.width;
  so.render.height = manifest.height;
  so.render.camera = manifest.camera;
  VICX_ASSIGN_OR_RETURN(RenderedSim sim, MakeRenderedSim(so));
  return sim.renderer->CameraMatrix(sim.env->model(), sim.env->data());
}

absl::StatusOr<RolloutResult> RunExpertRollout(sim::Env& env, sim::Renderer& renderer,
                                               uint64_t seed, const FrameSink& on_frame) {
  env.Reset(seed);
  RolloutResult out;
  sim::Frame frame;
  while (true) {
    VICX_RETURN_IF_ERROR(renderer.Render(env.model(), env.data(), &frame));
    VICX_RETURN_IF_ERROR(on_frame(frame, env.State()));
    ++out.frames;
    if (env.succeeded() || env.step() >= sim::kMaxEpisodeSteps) break;
    const sim::StepResult r = env.Step(env.ExpertAction());
    if (r.physics_warning) {
      return absl::InternalError(absl::StrCat("task '", env.task().info().name, "' seed ", seed,
                                              ": MuJoCo warned at step ", r.step,
                                              " (unstable simulation); episode discarded"));
    }
  }
  out.success = env.succeeded();
  out.success_step = env.success_step();
  return out;
}

absl::StatusOr<RenderedSim*> RenderedSimCache::Get(const std::string& task,
                                                   sim::Embodiment embodiment) {
  auto key = std::make_pair(task, embodiment);
  auto it = sims_.find(key);
  if (it == sims_.end()) {
    RenderedSimOptions so;
    so.task = task;
    so.embodiment = embodiment;
    so.scene_dir = scene_dir_;
    so.render = render_;
    VICX_ASSIGN_OR_RETURN(RenderedSim sim, MakeRenderedSim(so));
    it = sims_.emplace(key, std::move(sim)).first;
  }
  return &it->second;
}

}  // namespace vicx
