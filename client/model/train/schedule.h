// The learning-rate schedule of V2T-ICON training (the paper's Appendix A.2).
//
// A linear warmup over the first `warmup_frac` of the steps, then a cosine from the peak down
// to `final_frac` x peak at the last step. Muon and AdamW follow the same curve. Kept free of
// LibTorch so that it is cheap to include and to test.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace vicx::train {

struct LrSchedule {
  double lr = 1e-4;          // peak
  int64_t steps = 1;         // total optimizer steps of the run
  double warmup_frac = 0.1;  // share of the steps spent warming up
  double final_frac = 0.1;   // lr at the end, relative to the peak

  int64_t warmup_steps() const {
    return std::clamp<int64_t>(int64_t(std::llround(warmup_frac * double(steps))), 0, steps);
  }

  // The lr of the update made at step `step` (0-based). The first warmup step already uses
  // lr / warmup rather than 0, so that no update is wasted; `step == steps` (one past the last
  // update) gives exactly final_frac * lr.
  double At(int64_t step) const {
    const int64_t warm = warmup_steps();
    if (step < warm) return lr * double(step + 1) / double(warm);
    const int64_t decay = steps - warm;
    if (decay <= 0) return lr;
    const double progress = std::clamp(double(step - warm) / double(decay), 0.0, 1.0);
    const double lo = final_frac * lr;
    return lo + (lr - lo) * 0.5 * (1.0 + std::cos(M_PI * progress));
  }
};

}  // namespace vicx::train
