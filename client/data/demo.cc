#include "client/data/demo.h"

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"
#include "core/image/video.h"
#include "sim/env.h"
#include "sim/expert_rollout.h"
#include "sim/renderer.h"
#include "sim/task_registry.h"

namespace vicx {

absl::StatusOr<std::vector<DemoRow>> RunDemo(const DemoOptions& o) {
  VICX_ASSIGN_OR_RETURN(sim::GlBackend gl, sim::ParseGlBackend(o.gl));
  VICX_RETURN_IF_ERROR(MakeDirs(o.out_dir));
  const bool metaworld = !o.scene_dir.empty();
  const std::vector<std::string> tasks = !o.tasks.empty() ? o.tasks
                                         : metaworld      ? sim::MetaWorldTaskNames()
                                                          : sim::AllTaskNames();
  if (o.embodiments.empty()) return absl::InvalidArgumentError("--embodiment: no embodiment given");
  for (const std::string& e : o.embodiments) {
    VICX_RETURN_IF_ERROR(sim::ResolveEmbodiment(e, metaworld, "--embodiment").status());
  }
  for (const std::string& t : tasks) {
    if (auto made = sim::MakeTask(t); !made.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("--tasks: ", made.status().message()));
    }
  }
  std::vector<DemoRow> rows;
  for (const std::string& emb_name : o.embodiments) {
    VICX_ASSIGN_OR_RETURN(sim::Embodiment emb, sim::ParseEmbodiment(emb_name));
    for (const std::string& task : tasks) {
      RenderedSimOptions so;
      so.task = task;
      so.embodiment = emb;
      so.scene_dir = o.scene_dir;
      so.render.width = o.width;
      so.render.height = o.height;
      so.render.camera = o.camera;
      so.render.backend = gl;
      VICX_ASSIGN_OR_RETURN(RenderedSim rs, MakeRenderedSim(so));
      const std::string base = JoinPath(o.out_dir, absl::StrCat(task, "-", emb_name));
      DemoRow row;
      row.task = task;
      row.embodiment = emb_name;
      row.video = base + ".mp4";
      row.strip = base + ".png";
      // Play at 20 fps: a quarter of the 80 Hz control rate, slow enough to follow contacts.
      VICX_ASSIGN_OR_RETURN(auto video, Mp4Writer::Open(row.video, 2 * o.width, o.height, 20.0));
      std::vector<Image> strip;
      int frame_index = 0;
      VICX_ASSIGN_OR_RETURN(RolloutResult r,
                            RunExpertRollout(*rs.env, *rs.renderer, o.seed,
                                             [&](const sim::Frame& f, const RobotState&) {
                                               Image pair = TileImages({&f.rgb, &f.arm_only}, 2);
                                               if (frame_index++ % 10 == 0) strip.push_back(pair);
                                               return video->Write(pair);
                                             }));
      VICX_RETURN_IF_ERROR(video->Close());
      row.success = r.success;
      row.steps = r.frames - 1;
      std::vector<const Image*> ptrs;
      for (const Image& im : strip) ptrs.push_back(&im);
      VICX_RETURN_IF_ERROR(WritePngAtomic(row.strip, TileImages(ptrs, 5)));
      rows.push_back(row);
    }
  }
  return rows;
}

}  // namespace vicx
