// Kept in its own translation unit (without the precompiled LibTorch header) so that a new
// revision recompiles only this file.
#include "client/model/train/trainer.h"

#ifndef VICX_GIT_REVISION
#define VICX_GIT_REVISION "unknown"
#endif

namespace vicx::train {

const char* GitRevision() { return VICX_GIT_REVISION; }

}  // namespace vicx::train
