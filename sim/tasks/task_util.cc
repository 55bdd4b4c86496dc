#include "sim/tasks/task_util.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace vicx::sim {

void SetFreeJointPos(const mjModel* m, mjData* d, int joint, const Vec3& pos) {
  const int qa = m->jnt_qposadr[joint], va = m->jnt_dofadr[joint];
  const double q[7] = {pos[0], pos[1], pos[2], 1, 0, 0, 0};
  std::copy(q, q + 7, d->qpos + qa);
  std::fill(d->qvel + va, d->qvel + va + 6, 0.0);
}

void SetJointQpos(const mjModel* m, mjData* d, int joint, double q) {
  d->qpos[m->jnt_qposadr[joint]] = q;
  d->qvel[m->jnt_dofadr[joint]] = 0;
}

void SetBodyPos(mjModel* m, int body, const Vec3& pos) {
  std::copy(pos.begin(), pos.end(), m->body_pos + 3 * body);
}

void SetSitePos(mjModel* m, int site, const Vec3& pos) {
  std::copy(pos.begin(), pos.end(), m->site_pos + 3 * site);
}

absl::Status ParamsToVec(const std::vector<double>& p, Vec3* out) {
  if (p.size() != 3) {
    return absl::InvalidArgumentError(absl::StrCat("task expects 3 parameters, got ", p.size()));
  }
  *out = {p[0], p[1], p[2]};
  return absl::OkStatus();
}

}  // namespace vicx::sim
