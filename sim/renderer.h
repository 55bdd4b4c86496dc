// Offscreen rendering of the scene: RGB frame, arm-only frame and robot mask.
//
// The arm-only frame is what V2T-ICON sees (the paper's SAM3 step): robot pixels copied from
// the RGB render, everything else black. The mask comes from MuJoCo's segmentation render
// (geom ids encoded as colours), so it is exact, including occlusion by objects in front of the
// arm. Robot geoms are all geoms under the root body that holds `right_arm_base_link`.
//
// Image convention: MuJoCo's buffer rows are bottom-up; we write them top-down unchanged. With
// the Meta-World cameras (whose up axis points down) this gives Meta-World's familiar frames:
// upright, mirrored left-right.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "absl/status/statusor.h"
#include "core/image/camera.h"
#include "core/image/image.h"
#include "sim/gl_context.h"

namespace vicx::sim {

// 224 x 224 by default: the input size of ViT-style encoders (DINOv2's 16 x 16 patch grid),
// about 5 mm per pixel across the workspace from corner4, and small enough that two renders
// plus PNG encoding cost about 10 ms a frame on one core (tests/bench/sim_bench).
inline constexpr int kDefaultRenderSize = 224;

struct RenderOptions {
  int width = kDefaultRenderSize;
  int height = kDefaultRenderSize;
  std::string camera = "corner4";
  GlBackend backend = GlBackend::kOsmesa;
};

// The side of the shadow map a renderer of width x height allocates: the model's, but no more
// than the power of two that gives kShadowTexelsPerPixel texels per rendered pixel. Meta-World's
// scenes ask for 4096, whose software rasterization is a third of each 224 px frame; at 1024 the
// arm-only frames differ from 4096's by under one grey level (PSNR 50 dB on a button-press
// episode).
inline constexpr int kShadowTexelsPerPixel = 4;
int ShadowMapSize(int model_size, int width, int height);

struct Frame {
  Image rgb;       // full scene (empty when not requested and not needed)
  Image arm_only;  // robot pixels, black elsewhere
  Image mask;      // 1 channel: 255 robot, 0 elsewhere
};

class Renderer {
 public:
  // `m` must outlive the renderer; its offscreen buffer must be at least width x height.
  static absl::StatusOr<std::unique_ptr<Renderer>> Create(const mjModel* m, const RenderOptions& o);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  absl::Status Render(const mjModel* m, mjData* d, Frame* out);
  // Only the RGB pass (cheaper, for videos of the full scene).
  absl::Status RenderRgb(const mjModel* m, mjData* d, Image* out);
  // The RGB pass with the robot's geoms left out (nor do they cast shadows): the clean plate
  // that background-difference segmentation needs.
  absl::Status RenderRgbWithoutRobot(const mjModel* m, mjData* d, Image* out);

  // Unbinds the GL context from this thread, so another thread may render next (see
  // GlContext::Release). Rendering again on any thread binds it again. Every GL call of a
  // renderer holds LockGl, so renderers on different threads are safe with any backend.
  void ReleaseContext();

  const RenderOptions& options() const { return options_; }
  int robot_geom_count() const;

  // Where the world point `p` appears in this renderer's frames, as (column, row) in pixels
  // with the frames' top-down row order (for drawing paths over renders); `d` must be past
  // mj_kinematics or mj_camlight for the camera pose. Points behind the camera give NaN.
  std::array<double, 2> Project(const mjModel* m, const mjData* d,
                                const std::array<double, 3>& p) const;
  // The camera as a matrix Project applies (see core/image/camera.h), for tools that record it.
  vicx::CameraMatrix CameraMatrix(const mjModel* m, const mjData* d) const;

 private:
  Renderer() = default;
  absl::Status Pass(bool segment, uint8_t* dst);

  RenderOptions options_;
  std::unique_ptr<GlContext> gl_;
  mjvScene scn_;
  mjvCamera cam_;
  mjvOption opt_;
  mjrContext con_;
  bool scene_made_ = false, context_made_ = false;
  std::vector<uint8_t> is_robot_geom_;  // per model geom
  std::vector<uint8_t> seg_;
};

}  // namespace vicx::sim
