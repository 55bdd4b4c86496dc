// Which arms the learned networks may learn from, and which may choose their settings.
//
// The embodiment family's seeds are split by role (sim/embodiment.h): training data takes
// canonical and family arms below kFamilyValidationSeedStart, settings are chosen on family
// arms from there to kFamilyTestSeedStart, and `industrial`, Meta-World's Sawyer and the family
// arms from kFamilyTestSeedStart on only ever measure. Every trainer checks each episode it
// reads against this split, so a test arm cannot leak in through a mislabelled directory.
#pragma once

#include "absl/status/status.h"
#include "core/data/dataset.h"

namespace vicx::train {

// OK for canonical and training-range family arms; else an error naming `flag`, the episode
// and its arm.
absl::Status CheckTrainingArm(const EpisodeMeta& e, const char* flag);
// OK for validation-range family arms only.
absl::Status CheckValidationArm(const EpisodeMeta& e, const char* flag);

}  // namespace vicx::train
