// PlanRequest / PlanVideo <-> vicx.v1.GenerateRequest / GenerateResponse: the one translation of
// the planner contract, used by the gRPC planner client and by vicx-videogen.
#pragma once

#include "absl/status/statusor.h"
#include "client/rpc/video_planner.h"
#include "vicx/v1/planner.pb.h"

namespace vicx {

// The snapshot (if any) is encoded into the request.
absl::StatusOr<vicx::v1::GenerateRequest> ToGenerateRequest(const PlanRequest& request);

// A request as the server reads it; `snapshot` receives the decoded snapshot (request.snapshot
// points at it when the request carries one). Errors name the field.
absl::StatusOr<PlanRequest> FromGenerateRequest(const vicx::v1::GenerateRequest& request,
                                                sim::Snapshot* snapshot);

// Frames in `encoding` (PNG or RAW_RGB8; masks are always gray PNG).
absl::StatusOr<vicx::v1::GenerateResponse> ToGenerateResponse(
    const PlanVideo& plan, vicx::v1::ImageEncoding encoding = vicx::v1::IMAGE_ENCODING_PNG);

// Checks every frame (decoded with the limits of a 512-frame, 1024-pixel video), that states and
// masks are one per frame when present, and that the kind is known.
absl::StatusOr<PlanVideo> FromGenerateResponse(const vicx::v1::GenerateResponse& response);

}  // namespace vicx
