// A byte encoding of env snapshots, so a simulator state can cross a process boundary: the
// oracle video planner behind vicx-videogen continues the client's rollout from it.
//
// Layout (little-endian): "VXSN", u32 version 1, f64 time, i32 step, u64 seed, u8 succeeded,
// i32 success_step, then 10 arrays (qpos, qvel, act, ctrl, qacc_warmstart, mocap_pos,
// mocap_quat, body_pos, site_pos, task_params), each a u32 count and that many f64. Decoding
// checks every length against the bytes present; whether the arrays fit a model is checked by
// Env::Restore, which changes nothing on a mismatch.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "sim/env.h"

namespace vicx::sim {

std::string EncodeSnapshot(const Snapshot& s);
absl::StatusOr<Snapshot> DecodeSnapshot(absl::string_view bytes);

}  // namespace vicx::sim
