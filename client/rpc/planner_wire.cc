#include "client/rpc/planner_wire.h"

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "proto/frame_codec.h"
#include "sim/snapshot_codec.h"

namespace vicx {
namespace {

namespace pb = vicx::v1;

constexpr int kMaxPlanFrames = 512;
constexpr int kMaxPlanSide = 1024;

}  // namespace

absl::StatusOr<pb::GenerateRequest> ToGenerateRequest(const PlanRequest& r) {
  pb::GenerateRequest q;
  if (!r.observation.empty()) {
    VICX_ASSIGN_OR_RETURN(*q.mutable_image(), EncodeFrame(r.observation, pb::IMAGE_ENCODING_PNG));
  }
  q.set_prompt(r.prompt);
  q.set_num_frames(uint32_t(std::max(0, r.num_frames)));
  q.set_task(r.task);
  q.set_seed(r.seed);
  if (r.embodiment) q.set_embodiment(sim::EmbodimentName(*r.embodiment));
  q.set_cycle(uint32_t(std::max(0, r.cycle)));
  if (r.snapshot != nullptr) q.set_oracle_snapshot(sim::EncodeSnapshot(*r.snapshot));
  return q;
}

absl::StatusOr<PlanRequest> FromGenerateRequest(const pb::GenerateRequest& q,
                                                sim::Snapshot* snapshot) {
  PlanRequest r;
  if (q.num_frames() < 2 || q.num_frames() > uint32_t(kMaxPlanFrames)) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_frames: ", q.num_frames(), " is outside 2..", kMaxPlanFrames));
  }
  r.num_frames = int(q.num_frames());
  if (q.has_image()) {
    VICX_ASSIGN_OR_RETURN(r.observation, DecodeFrame(q.image(), kMaxPlanSide, "image"));
  }
  r.prompt = q.prompt();
  r.task = q.task();
  r.seed = q.seed();
  r.cycle = q.cycle() == 0 ? 1 : int(q.cycle());
  if (!q.embodiment().empty()) {
    auto e = sim::ParseEmbodiment(q.embodiment());
    if (!e.ok())
      return absl::InvalidArgumentError(absl::StrCat("embodiment: ", e.status().message()));
    r.embodiment = *e;
  }
  if (!q.oracle_snapshot().empty()) {
    auto s = sim::DecodeSnapshot(q.oracle_snapshot());
    if (!s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("oracle_snapshot: ", s.status().message()));
    }
    *snapshot = std::move(*s);
    r.snapshot = snapshot;
  }
  return r;
}

absl::StatusOr<pb::GenerateResponse> ToGenerateResponse(const PlanVideo& plan,
                                                        pb::ImageEncoding encoding) {
  pb::GenerateResponse resp;
  resp.set_kind(plan.arm_only ? pb::INPUT_KIND_ARM_ONLY : pb::INPUT_KIND_FULL_SCENE);
  for (const Image& f : plan.frames) {
    VICX_ASSIGN_OR_RETURN(*resp.add_frames(), EncodeFrame(f, encoding));
  }
  for (const RobotState& s : plan.true_states) {
    pb::RobotState* o = resp.add_oracle_states();
    o->set_x(s[0]);
    o->set_y(s[1]);
    o->set_z(s[2]);
    o->set_gripper(s[3]);
  }
  for (const Image& m : plan.masks) {  // gray PNG: the codec's frames are RGB only
    pb::Frame* f = resp.add_oracle_masks();
    f->set_encoding(pb::IMAGE_ENCODING_PNG);
    f->set_width(uint32_t(m.width));
    f->set_height(uint32_t(m.height));
    VICX_ASSIGN_OR_RETURN(*f->mutable_data(), EncodePng(m, 1));
  }
  return resp;
}

absl::StatusOr<PlanVideo> FromGenerateResponse(const pb::GenerateResponse& resp) {
  PlanVideo plan;
  if (resp.kind() != pb::INPUT_KIND_UNSPECIFIED && resp.kind() != pb::INPUT_KIND_ARM_ONLY &&
      resp.kind() != pb::INPUT_KIND_FULL_SCENE) {
    return absl::InvalidArgumentError(absl::StrCat("kind: unknown value ", int(resp.kind())));
  }
  plan.arm_only = resp.kind() != pb::INPUT_KIND_FULL_SCENE;
  FrameLimits limits;
  limits.max_frames = kMaxPlanFrames;
  limits.max_side = kMaxPlanSide;
  VICX_ASSIGN_OR_RETURN(plan.frames, DecodeFrames(resp.frames(), limits, "frames"));
  const int n = resp.frames_size();
  if (resp.oracle_states_size() != 0 && resp.oracle_states_size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("oracle_states: ", resp.oracle_states_size(), " states for ", n, " frames"));
  }
  for (const pb::RobotState& s : resp.oracle_states()) {
    plan.true_states.push_back({s.x(), s.y(), s.z(), s.gripper()});
  }
  if (resp.oracle_masks_size() != 0 && resp.oracle_masks_size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("oracle_masks: ", resp.oracle_masks_size(), " masks for ", n, " frames"));
  }
  for (int i = 0; i < resp.oracle_masks_size(); ++i) {
    const std::string field = absl::StrCat("oracle_masks[", i, "]");
    auto m = DecodePng(resp.oracle_masks(i).data());
    if (!m.ok()) return absl::InvalidArgumentError(absl::StrCat(field, ": ", m.status().message()));
    if (m->channels != 1 || m->width != plan.frames[size_t(i)].width ||
        m->height != plan.frames[size_t(i)].height) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, ": a 1-channel mask of the frame's size is required"));
    }
    plan.masks.push_back(std::move(*m));
  }
  return plan;
}

}  // namespace vicx
