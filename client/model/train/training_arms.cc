#include "client/model/train/training_arms.h"

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "sim/embodiment.h"

namespace vicx::train {

absl::Status CheckTrainingArm(const EpisodeMeta& e, const char* flag) {
  VICX_ASSIGN_OR_RETURN(sim::Embodiment arm, sim::ParseEmbodiment(e.embodiment));
  const bool training = arm.kind == sim::EmbodimentKind::kCanonical ||
                        (arm.kind == sim::EmbodimentKind::kFamily &&
                         arm.family_seed < sim::kFamilyValidationSeedStart);
  if (!training) {
    return absl::InvalidArgumentError(absl::StrCat(
        flag, ": episode '", e.id, "' is of arm '", e.embodiment,
        "', which is kept for choosing settings or measuring; training takes canonical and "
        "family arms below ",
        sim::kFamilyValidationSeedStart, " only"));
  }
  return absl::OkStatus();
}

absl::Status CheckValidationArm(const EpisodeMeta& e, const char* flag) {
  VICX_ASSIGN_OR_RETURN(sim::Embodiment arm, sim::ParseEmbodiment(e.embodiment));
  const bool validation = arm.kind == sim::EmbodimentKind::kFamily &&
                          arm.family_seed >= sim::kFamilyValidationSeedStart &&
                          arm.family_seed < sim::kFamilyTestSeedStart;
  if (!validation) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": episode '", e.id, "' is of arm '", e.embodiment,
                     "'; settings are chosen on family arms ", sim::kFamilyValidationSeedStart,
                     "..", sim::kFamilyTestSeedStart - 1, " only"));
  }
  return absl::OkStatus();
}

}  // namespace vicx::train
