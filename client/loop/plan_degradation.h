// Degradation profiles of the oracle video planner: what makes generated plans hard, emulated.
//
// The oracle knows the physics, so its plans are perfect; a video model's are not. A profile
// draws, once per planning cycle, a plan error (with probability `target_error_prob` the whole
// motion is displaced horizontally by a few centimetres, ramping in over the first frames, the
// way a model misjudges where an object is), a playback speed (the video runs faster or slower
// than real time), a blur, and a colour/lighting shift; and per frame, pixel noise and a small
// camera jitter (a translation of the image). Everything is drawn from a seeded Rng, so a plan
// is reproducible from (run seed, cycle).
//
// `clean` is the identity. `generative` is the default stand-in for a video model; its values
// were fixed before V2T-ICON was measured against it (issue 6) and are not tuned to results.
// It is not a claim about any particular model (Wan, Veo): only a reproducible source of the
// error kinds such models show.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/flags.h"
#include "core/base/rng.h"
#include "core/image/image.h"

namespace vicx {

struct DegradationProfile {
  std::string name = "clean";
  double target_error_prob = 0;  // per cycle
  double target_error_min_m = 0.03, target_error_max_m = 0.06;
  int target_error_ramp_steps = 15;     // env steps over which the offset grows to its full size
  double speed_min = 1, speed_max = 1;  // env steps per plan frame, uniform per cycle
  double blur_sigma_max_px = 0;         // Gaussian blur sigma, uniform in [0, max] per cycle
  double noise_sigma = 0;               // per-pixel Gaussian noise, 0..255 units
  double color_gain = 0;                // per-channel gain uniform in [1 - g, 1 + g] per cycle
  double brightness = 0;                // offset uniform in [-b, b] per cycle (robot pixels)
  double jitter_px = 0;                 // per-frame translation uniform in [-j, j] px, x and y
};

// "clean" or "generative"; anything else is an error listing the names.
absl::StatusOr<DegradationProfile> NamedProfile(const std::string& name);

// Ranges checked, errors name the flag (--plan-error-prob and so on).
absl::Status ValidateProfile(const DegradationProfile& p);

// Flags for every knob: `--profile NAME` picks the base, each knob flag overrides it.
// Call Resolve() after parsing.
class DegradationFlags {
 public:
  void Register(FlagSet& f);
  absl::StatusOr<DegradationProfile> Resolve() const;
  // The command line that makes another program (vicx-videogen) resolve to `p`.
  static std::vector<std::string> ToArgs(const DegradationProfile& p);

 private:
  std::string profile_ = "generative";
  DegradationProfile set_;  // knob values given on the command line (NaN / -1: not given)
  bool initialised_ = false;
};

// What one cycle's plan got.
struct CycleDegradation {
  bool target_error = false;
  double offset_x = 0, offset_y = 0;  // metres
  double speed = 1;
  double blur_sigma = 0;
  double gain[3] = {1, 1, 1};
  double brightness = 0;
};

CycleDegradation DrawCycle(const DegradationProfile& p, Rng& rng);

// Degrades one frame in place: colour/lighting on the pixels `*mask` marks as robot (an empty
// mask: every pixel), blur, noise, jitter. The mask (1 channel, the frame's size) is then moved
// by the same jitter, so that it stays the mask of what the frame shows. A no-op for the
// identity.
void DegradeFrame(const DegradationProfile& p, const CycleDegradation& c, Rng& rng, Image* frame,
                  Image* mask);

}  // namespace vicx
