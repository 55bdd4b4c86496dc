// The window agreement check: whether V2T-ICON's answer for a whole model window is trusted.
//
// The network reads a window of frames, each with its references, and answers one state per
// frame. On arms like those it was trained on its answers stay near those references: over a
// window, the median distance between the network's hand and its references' mean hand is a few
// centimetres. On an arm unlike all of them it can be far off throughout, even with that very
// arm's references at hand (Meta-World's Sawyer, docs/metaworld-benchmark.md), and then the
// references' own mean (the kNN answer) is the better one. The check compares that median, per
// window, with a limit set on validation videos of arms the model may serve (`vicx
// calibrate-agreement`): past it, every frame of the window gets its references' mean state.
// Per window, so that a stream and a whole video are judged alike. Unlike the context gate it
// reads no similarity, so it needs no store of its own.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace vicx::calib {

struct WindowAgreement {
  bool enabled = false;
  double max_median_m = 0;  // a window whose median distance exceeds it gets its references
  std::string calibration;  // how the limit was chosen, for people (free text)
};

inline constexpr double kMaxWindowMedianM = 10;

// 0 < max_median_m <= kMaxWindowMedianM when enabled.
absl::Status ValidateWindowAgreement(const WindowAgreement& a);

// The median of a window's per-frame distances (m) between the network's hand and its
// references' mean; 0 for none.
double WindowMedianDistance(std::vector<double> distances_m);

// Whether the network's answer for a window with these distances is kept: always when the
// check is off or the window read no references.
bool WindowTrusted(const WindowAgreement& a, const std::vector<double>& distances_m);

}  // namespace vicx::calib
