#include "sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace vicx::sim {

int ShadowMapSize(int model_size, int width, int height) {
  const int wanted = kShadowTexelsPerPixel * std::max(width, height);
  int size = 1;
  while (size < wanted) size *= 2;
  return std::min(model_size, size);
}

absl::StatusOr<std::unique_ptr<Renderer>> Renderer::Create(const mjModel* m,
                                                           const RenderOptions& o) {
  if (o.width <= 0 || o.height <= 0 || o.width > 4096 || o.height > 4096) {
    return absl::InvalidArgumentError(
        absl::StrCat("render size ", o.width, "x", o.height, " is outside 1..4096"));
  }
  if (o.width > m->vis.global.offwidth || o.height > m->vis.global.offheight) {
    return absl::InvalidArgumentError(absl::StrCat(
        "render size ", o.width, "x", o.height, " exceeds the model's offscreen buffer ",
        m->vis.global.offwidth, "x", m->vis.global.offheight));
  }
  std::unique_ptr<Renderer> r(new Renderer());
  r->options_ = o;
  const int cam = mj_name2id(m, mjOBJ_CAMERA, o.camera.c_str());
  if (cam < 0)
    return absl::InvalidArgumentError(absl::StrCat("model has no camera named '", o.camera, "'"));
  const int arm_base = mj_name2id(m, mjOBJ_BODY, "right_arm_base_link");
  if (arm_base < 0) return absl::InvalidArgumentError("model has no body 'right_arm_base_link'");
  const int robot_root = m->body_rootid[arm_base];
  r->is_robot_geom_.resize(m->ngeom);
  for (int g = 0; g < m->ngeom; ++g) {
    r->is_robot_geom_[g] = m->body_rootid[m->geom_bodyid[g]] == robot_root;
  }
  const std::unique_lock<std::mutex> gl_lock = LockGl(o.backend);
  VICX_ASSIGN_OR_RETURN(r->gl_, GlContext::Create(o.backend, o.width, o.height));
  mjv_defaultCamera(&r->cam_);
  r->cam_.type = mjCAMERA_FIXED;
  r->cam_.fixedcamid = cam;
  mjv_defaultOption(&r->opt_);
  for (int i = 0; i < mjNGROUP; ++i) r->opt_.sitegroup[i] = 0;  // goal markers stay invisible
  mjv_defaultScene(&r->scn_);
  mjv_makeScene(m, &r->scn_, 2000);
  r->scene_made_ = true;
  mjr_defaultContext(&r->con_);
  // mjr_makeContext sizes the shadow map from the model; a shallow copy changes only that.
  mjModel sized = *m;
  sized.vis.quality.shadowsize = ShadowMapSize(m->vis.quality.shadowsize, o.width, o.height);
  mjr_makeContext(&sized, &r->con_, mjFONTSCALE_100);
  r->context_made_ = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &r->con_);
  if (r->con_.currentBuffer != mjFB_OFFSCREEN) {
    return absl::UnavailableError("offscreen framebuffer is not available");
  }
  r->seg_.resize(size_t(o.width) * o.height * 3);
  return r;
}

Renderer::~Renderer() {
  const std::unique_lock<std::mutex> gl_lock = LockGl(options_.backend);
  if (gl_) (void)gl_->MakeCurrent();
  if (context_made_) mjr_freeContext(&con_);
  if (scene_made_) mjv_freeScene(&scn_);
}

void Renderer::ReleaseContext() {
  const std::unique_lock<std::mutex> gl_lock = LockGl(options_.backend);
  gl_->Release();
}

vicx::CameraMatrix Renderer::CameraMatrix(const mjModel* m, const mjData* d) const {
  const int cam = cam_.fixedcamid;
  const double* pos = d->cam_xpos + 3 * cam;
  const double* R = d->cam_xmat + 9 * cam;  // columns: the camera's right, up and back axes
  // Row k of the camera-frame coordinates c = R^T (p - pos), as a row over (x, y, z, 1).
  double a[3][4];
  for (int k = 0; k < 3; ++k) {
    a[k][3] = 0;
    for (int i = 0; i < 3; ++i) {
      a[k][i] = R[3 * i + k];
      a[k][3] -= R[3 * i + k] * pos[i];
    }
  }
  constexpr double kPi = 3.14159265358979323846;
  const double f = 0.5 * options_.height / std::tan(0.5 * m->cam_fovy[cam] * kPi / 180.0);
  // The camera looks along -c2, so w = -c2. GL's buffer is bottom-up and our rows keep its
  // order, so "up" in the view is +row.
  vicx::CameraMatrix P;
  for (int i = 0; i < 4; ++i) {
    P[i] = f * a[0][i] - 0.5 * options_.width * a[2][i];
    P[4 + i] = f * a[1][i] - 0.5 * options_.height * a[2][i];
    P[8 + i] = -a[2][i];
  }
  return P;
}

std::array<double, 2> Renderer::Project(const mjModel* m, const mjData* d,
                                        const std::array<double, 3>& p) const {
  return ProjectPoint(CameraMatrix(m, d), p);
}

int Renderer::robot_geom_count() const {
  int n = 0;
  for (uint8_t b : is_robot_geom_) n += b;
  return n;
}

absl::Status Renderer::Pass(bool segment, uint8_t* dst) {
  scn_.flags[mjRND_SEGMENT] = segment;
  scn_.flags[mjRND_IDCOLOR] = segment;
  const mjrRect vp = {0, 0, options_.width, options_.height};
  mjr_render(vp, &scn_, &con_);
  mjr_readPixels(dst, nullptr, vp, &con_);
  return absl::OkStatus();
}

absl::Status Renderer::RenderRgb(const mjModel* m, mjData* d, Image* out) {
  const std::unique_lock<std::mutex> gl_lock = LockGl(options_.backend);
  VICX_RETURN_IF_ERROR(gl_->MakeCurrent());
  mjv_updateScene(m, d, &opt_, nullptr, &cam_, mjCAT_ALL, &scn_);
  *out = Image(options_.width, options_.height, 3);
  return Pass(false, out->pixels.data());
}

absl::Status Renderer::RenderRgbWithoutRobot(const mjModel* m, mjData* d, Image* out) {
  const std::unique_lock<std::mutex> gl_lock = LockGl(options_.backend);
  VICX_RETURN_IF_ERROR(gl_->MakeCurrent());
  mjv_updateScene(m, d, &opt_, nullptr, &cam_, mjCAT_ALL, &scn_);
  int kept = 0;
  for (int i = 0; i < scn_.ngeom; ++i) {
    const mjvGeom& g = scn_.geoms[i];
    const bool robot =
        g.objtype == mjOBJ_GEOM && g.objid >= 0 && g.objid < m->ngeom && is_robot_geom_[g.objid];
    if (!robot) scn_.geoms[kept++] = g;
  }
  scn_.ngeom = kept;
  *out = Image(options_.width, options_.height, 3);
  return Pass(false, out->pixels.data());
}

absl::Status Renderer::Render(const mjModel* m, mjData* d, Frame* out) {
  const int w = options_.width, h = options_.height;
  out->rgb = Image(w, h, 3);
  {
    const std::unique_lock<std::mutex> gl_lock = LockGl(options_.backend);
    VICX_RETURN_IF_ERROR(gl_->MakeCurrent());
    mjv_updateScene(m, d, &opt_, nullptr, &cam_, mjCAT_ALL, &scn_);
    VICX_RETURN_IF_ERROR(Pass(false, out->rgb.pixels.data()));
    VICX_RETURN_IF_ERROR(Pass(true, seg_.data()));
  }
  scn_.flags[mjRND_SEGMENT] = scn_.flags[mjRND_IDCOLOR] = 0;
  out->arm_only = Image(w, h, 3);
  out->mask = Image(w, h, 1);
  const size_t n = size_t(w) * h;
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* s = &seg_[3 * i];
    const int id = s[0] | (s[1] << 8) | (s[2] << 16);  // segid + 1; 0 is background
    if (id == 0 || id > scn_.ngeom) continue;
    const mjvGeom& g = scn_.geoms[id - 1];
    if (g.objtype != mjOBJ_GEOM || g.objid < 0 || g.objid >= m->ngeom || !is_robot_geom_[g.objid]) {
      continue;
    }
    out->mask.pixels[i] = 255;
    std::memcpy(&out->arm_only.pixels[3 * i], &out->rgb.pixels[3 * i], 3);
  }
  return absl::OkStatus();
}

}  // namespace vicx::sim
