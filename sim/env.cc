#include "sim/env.h"

#include <algorithm>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/rng.h"
#include "core/base/status_macros.h"
#include "sim/task_registry.h"

namespace vicx::sim {
namespace {

const double kMocapQuat[4] = {0.70710678118654752, 0, 0.70710678118654752, 0};

// Weld eq_data in MuJoCo 2.2.2: anchor(3), relpos(3), relquat(4), torquescale(1).
constexpr double kWeldData[11] = {0, 0, 0, 0, 0, 0, -1, 0, 0, 0, 5};

template <typename T>
std::vector<double> Copy(const T* p, int n) {
  return std::vector<double>(p, p + n);
}

absl::Status CopyBack(const std::vector<double>& src, double* dst, int n, const char* what) {
  if (int(src.size()) != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("snapshot field '", what, "' has ", src.size(), " values, model needs ", n));
  }
  std::copy(src.begin(), src.end(), dst);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<int> FindId(const mjModel* m, mjtObj type, const char* name) {
  const int id = mj_name2id(m, type, name);
  if (id < 0) {
    const char* kind = type == mjOBJ_BODY    ? "body"
                       : type == mjOBJ_SITE  ? "site"
                       : type == mjOBJ_JOINT ? "joint"
                       : type == mjOBJ_GEOM  ? "geom"
                                             : "element";
    return absl::NotFoundError(absl::StrCat("model has no ", kind, " named '", name, "'"));
  }
  return id;
}

Vec3 SimView::hand() const { return body_pos(hand_id); }

double SimView::finger_gap() const { return Dist(site_pos(right_ee_site), site_pos(left_ee_site)); }

Vec3 SimView::tcp() const {
  const Vec3 r = site_pos(right_ee_site), l = site_pos(left_ee_site);
  return {(r[0] + l[0]) / 2, (r[1] + l[1]) / 2, (r[2] + l[2]) / 2};
}

absl::StatusOr<mjModel*> LoadModelFromString(const std::string& xml) {
  // mjVFS is about 2 MB; keep it off the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* kName = "vicx_scene.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(xml.size())) != 0) {
    return absl::InternalError("cannot allocate the MuJoCo virtual file");
  }
  std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), kName)], xml.data(), xml.size());
  char err[1024] = {0};
  mjModel* m = mj_loadXML(kName, vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (!m) return absl::InvalidArgumentError(absl::StrCat("MJCF does not compile: ", err));
  return m;
}

absl::StatusOr<std::string> MetaWorldScenePath(const std::string& scene_dir,
                                               const std::string& task) {
  VICX_ASSIGN_OR_RETURN(std::unique_ptr<Task> t, MakeTask(task));
  if (t->info().metaworld_xml.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--scene-dir: task '", task, "' is our own scene, with no Meta-World file"));
  }
  std::string path = JoinPath(scene_dir, t->info().metaworld_xml);
  if (!PathExists(path)) {
    return absl::NotFoundError(
        absl::StrCat("--scene-dir: no file '", path, "' for task '", task, "'"));
  }
  return path;
}

absl::StatusOr<std::unique_ptr<Env>> Env::Create(const EnvOptions& options) {
  std::unique_ptr<Env> env(new Env());
  env->options_ = options;
  VICX_ASSIGN_OR_RETURN(env->task_, MakeTask(options.task));
  if (options.offwidth <= 0 || options.offheight <= 0 || options.offwidth > 8192 ||
      options.offheight > 8192) {
    return absl::InvalidArgumentError("offscreen size must be within 1..8192");
  }
  VICX_RETURN_IF_ERROR(
      CheckSceneKind(options.embodiment, !options.scene_dir.empty(), "--embodiment"));
  if (options.scene_dir.empty()) {
    const std::string xml =
        BuildSceneXml(StyleFor(options.embodiment), env->task_->Parts(StyleFor(options.embodiment)),
                      options.offwidth, options.offheight);
    VICX_ASSIGN_OR_RETURN(env->m_, LoadModelFromString(xml));
  } else {
    VICX_ASSIGN_OR_RETURN(const std::string path,
                          MetaWorldScenePath(options.scene_dir, options.task));
    char err[1024] = {0};
    env->m_ = mj_loadXML(path.c_str(), nullptr, err, sizeof(err));
    if (!env->m_) return absl::InvalidArgumentError(absl::StrCat("'", path, "': ", err));
    env->m_->vis.global.offwidth = options.offwidth;
    env->m_->vis.global.offheight = options.offheight;
  }
  // No multisampling: anti-aliased RGB edges would blend table colours into the arm pixels
  // that the (never anti-aliased) segmentation pass marks as robot.
  env->m_->vis.quality.offsamples = 0;
  env->d_ = mj_makeData(env->m_);
  if (!env->d_) return absl::ResourceExhaustedError("mj_makeData failed");
  VICX_RETURN_IF_ERROR(env->Bind());
  VICX_RETURN_IF_ERROR(env->task_->Bind(env->m_));
  env->body_pos0_ = Copy(env->m_->body_pos, 3 * env->m_->nbody);
  env->site_pos0_ = Copy(env->m_->site_pos, 3 * env->m_->nsite);
  env->Reset(0);
  return env;
}

Env::~Env() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

absl::Status Env::Bind() {
  VICX_ASSIGN_OR_RETURN(const int mocap_body, FindId(m_, mjOBJ_BODY, "mocap"));
  mocap_id_ = m_->body_mocapid[mocap_body];
  if (mocap_id_ < 0) return absl::InvalidArgumentError("body 'mocap' is not a mocap body");
  VICX_ASSIGN_OR_RETURN(hand_id_, FindId(m_, mjOBJ_BODY, "hand"));
  VICX_ASSIGN_OR_RETURN(rclaw_id_, FindId(m_, mjOBJ_BODY, "rightclaw"));
  VICX_ASSIGN_OR_RETURN(lclaw_id_, FindId(m_, mjOBJ_BODY, "leftclaw"));
  VICX_ASSIGN_OR_RETURN(ree_site_, FindId(m_, mjOBJ_SITE, "rightEndEffector"));
  VICX_ASSIGN_OR_RETURN(lee_site_, FindId(m_, mjOBJ_SITE, "leftEndEffector"));
  VICX_ASSIGN_OR_RETURN(const int rj, FindId(m_, mjOBJ_JOINT, "r_close"));
  VICX_ASSIGN_OR_RETURN(const int lj, FindId(m_, mjOBJ_JOINT, "l_close"));
  ract_ = lact_ = -1;
  for (int i = 0; i < m_->nu; ++i) {
    if (m_->actuator_trntype[i] != mjTRN_JOINT) continue;
    if (m_->actuator_trnid[2 * i] == rj) ract_ = i;
    if (m_->actuator_trnid[2 * i] == lj) lact_ = i;
  }
  if (ract_ < 0 || lact_ < 0) {
    return absl::InvalidArgumentError("model lacks actuators on joints 'r_close' and 'l_close'");
  }
  weld_id_ = -1;
  for (int i = 0; i < m_->neq; ++i) {
    const int a = m_->eq_obj1id[i], b = m_->eq_obj2id[i];
    if (m_->eq_type[i] == mjEQ_WELD &&
        ((a == mocap_body && b == hand_id_) || (a == hand_id_ && b == mocap_body))) {
      weld_id_ = i;
    }
  }
  if (weld_id_ < 0)
    return absl::InvalidArgumentError("model has no weld between 'mocap' and 'hand'");
  arm_qpos_.clear();
  for (int j = 0; j < 7; ++j) {
    const std::string name = absl::StrCat("right_j", j);
    VICX_ASSIGN_OR_RETURN(const int id, FindId(m_, mjOBJ_JOINT, name.c_str()));
    arm_qpos_.push_back(m_->jnt_qposadr[id]);
  }
  return absl::OkStatus();
}

SimView Env::view() const { return SimView{m_, d_, hand_id_, ree_site_, lee_site_, ract_}; }

void Env::SetMocap(const Vec3& pos) {
  std::copy(pos.begin(), pos.end(), d_->mocap_pos + 3 * mocap_id_);
  std::copy(kMocapQuat, kMocapQuat + 4, d_->mocap_quat + 4 * mocap_id_);
}

void Env::Reset(uint64_t seed) {
  seed_ = seed;
  std::copy(body_pos0_.begin(), body_pos0_.end(), m_->body_pos);
  std::copy(site_pos0_.begin(), site_pos0_.end(), m_->site_pos);
  mj_resetData(m_, d_);
  for (int j = 0; j < 7; ++j) d_->qpos[arm_qpos_[j]] = kArmHome[j];
  std::copy(kWeldData, kWeldData + std::min<int>(11, mjNEQDATA),
            m_->eq_data + mjNEQDATA * weld_id_);
  mj_forward(m_, d_);
  // Hold the mocap at hand_init with the gripper open, as Meta-World's _reset_hand does.
  const TaskInfo& info = task_->info();
  for (int s = 0; s < kResetHoldSteps; ++s) {
    SetMocap(info.hand_init);
    d_->ctrl[ract_] = -1;
    d_->ctrl[lact_] = 1;
    for (int k = 0; k < kFrameSkip; ++k) mj_step(m_, d_);
  }
  Rng rng(SeedFor(seed, info.name.c_str()));
  task_->Reset(m_, d_, rng);
  mj_forward(m_, d_);
  step_ = 0;
  succeeded_ = false;
  success_step_ = -1;
}

StepResult Env::Step(const Action& action) {
  Action a;
  for (int i = 0; i < 4; ++i) {
    // NaN counts as 0 so a bad policy output cannot poison the state; +-inf clips like any
    // other out-of-range value.
    const double v = std::isnan(action[i]) ? 0.0 : action[i];
    a[i] = std::clamp(v, -1.0, 1.0);
  }
  const TaskInfo& info = task_->info();
  const double* cur = d_->mocap_pos + 3 * mocap_id_;
  Vec3 pos;
  for (int i = 0; i < 3; ++i) {
    pos[i] = std::clamp(cur[i] + a[i] / 100.0, info.hand_low[i], info.hand_high[i]);
  }
  SetMocap(pos);
  d_->ctrl[ract_] = a[3];
  d_->ctrl[lact_] = -a[3];
  int warnings_before = 0;
  for (int w = 0; w < mjNWARNING; ++w) warnings_before += d_->warning[w].number;
  for (int k = 0; k < kFrameSkip; ++k) mj_step(m_, d_);
  // mj_step leaves positions one substep stale; observers (state, experts, success, renderer)
  // read the post-step state, and only positions, so kinematics suffice (a full mj_forward
  // would cost 16% of the step).
  mj_kinematics(m_, d_);
  mj_camlight(m_, d_);
  ++step_;
  StepResult r;
  r.step = step_;
  r.success = task_->Success(view());
  if (r.success && !succeeded_) {
    succeeded_ = true;
    success_step_ = step_;
  }
  r.truncated = step_ >= kMaxEpisodeSteps;
  int warnings_after = 0;
  for (int w = 0; w < mjNWARNING; ++w) warnings_after += d_->warning[w].number;
  r.physics_warning = warnings_after != warnings_before;
  return r;
}

RobotState Env::State() const {
  const Vec3 h = Hand();
  const double* r = d_->xpos + 3 * rclaw_id_;
  const double* l = d_->xpos + 3 * lclaw_id_;
  const double dx = r[0] - l[0], dy = r[1] - l[1], dz = r[2] - l[2];
  const double open = std::clamp(std::sqrt(dx * dx + dy * dy + dz * dz) / 0.1, 0.0, 1.0);
  return {float(h[0]), float(h[1]), float(h[2]), float(open)};
}

Snapshot Env::Save() const {
  Snapshot s;
  s.time = d_->time;
  s.step = step_;
  s.seed = seed_;
  s.succeeded = succeeded_;
  s.success_step = success_step_;
  s.qpos = Copy(d_->qpos, m_->nq);
  s.qvel = Copy(d_->qvel, m_->nv);
  s.act = Copy(d_->act, m_->na);
  s.ctrl = Copy(d_->ctrl, m_->nu);
  s.qacc_warmstart = Copy(d_->qacc_warmstart, m_->nv);
  s.mocap_pos = Copy(d_->mocap_pos, 3 * m_->nmocap);
  s.mocap_quat = Copy(d_->mocap_quat, 4 * m_->nmocap);
  s.body_pos = Copy(m_->body_pos, 3 * m_->nbody);
  s.site_pos = Copy(m_->site_pos, 3 * m_->nsite);
  s.task_params = task_->params();
  return s;
}

absl::Status Env::Restore(const Snapshot& s) {
  // Validate every field before touching the simulation, so a bad snapshot changes nothing.
  const std::pair<const std::vector<double>*, int> sizes[] = {{&s.qpos, m_->nq},
                                                              {&s.qvel, m_->nv},
                                                              {&s.act, m_->na},
                                                              {&s.ctrl, m_->nu},
                                                              {&s.qacc_warmstart, m_->nv},
                                                              {&s.mocap_pos, 3 * m_->nmocap},
                                                              {&s.mocap_quat, 4 * m_->nmocap},
                                                              {&s.body_pos, 3 * m_->nbody},
                                                              {&s.site_pos, 3 * m_->nsite}};
  for (const auto& [v, n] : sizes) {
    if (int(v->size()) != n) {
      return absl::InvalidArgumentError("snapshot does not match this model (array sizes differ)");
    }
  }
  VICX_RETURN_IF_ERROR(task_->set_params(s.task_params));
  VICX_RETURN_IF_ERROR(CopyBack(s.body_pos, m_->body_pos, 3 * m_->nbody, "body_pos"));
  VICX_RETURN_IF_ERROR(CopyBack(s.site_pos, m_->site_pos, 3 * m_->nsite, "site_pos"));
  mj_resetData(m_, d_);
  d_->time = s.time;
  VICX_RETURN_IF_ERROR(CopyBack(s.qpos, d_->qpos, m_->nq, "qpos"));
  VICX_RETURN_IF_ERROR(CopyBack(s.qvel, d_->qvel, m_->nv, "qvel"));
  VICX_RETURN_IF_ERROR(CopyBack(s.act, d_->act, m_->na, "act"));
  VICX_RETURN_IF_ERROR(CopyBack(s.ctrl, d_->ctrl, m_->nu, "ctrl"));
  VICX_RETURN_IF_ERROR(CopyBack(s.qacc_warmstart, d_->qacc_warmstart, m_->nv, "qacc_warmstart"));
  VICX_RETURN_IF_ERROR(CopyBack(s.mocap_pos, d_->mocap_pos, 3 * m_->nmocap, "mocap_pos"));
  VICX_RETURN_IF_ERROR(CopyBack(s.mocap_quat, d_->mocap_quat, 4 * m_->nmocap, "mocap_quat"));
  mj_forward(m_, d_);
  // mj_forward refines the warm start; the rollout continues from the saved one.
  std::copy(s.qacc_warmstart.begin(), s.qacc_warmstart.end(), d_->qacc_warmstart);
  step_ = s.step;
  seed_ = s.seed;
  succeeded_ = s.succeeded;
  success_step_ = s.success_step;
  return absl::OkStatus();
}

}  // namespace vicx::sim
