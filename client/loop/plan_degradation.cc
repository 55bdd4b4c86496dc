#include "client/loop/plan_degradation.h"

#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace vicx {
namespace {

constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();

double Gaussian(Rng& rng) {  // Box-Muller; our Rng is platform-independent, so is this
  const double u1 = 1.0 - rng.Uniform(), u2 = rng.Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

// 65536 Gaussian samples of `sigma` (rounded), drawn once from a fixed seed: per-pixel noise
// indexes it with 16 random bits, a tenth of the cost of a Box-Muller draw per pixel.
const std::vector<int16_t>& NoiseTable(double sigma) {
  thread_local double cached_sigma = -1;
  thread_local std::vector<int16_t> table;
  if (sigma != cached_sigma) {
    Rng rng(SeedFor(0, "noise-table"));
    table.resize(65536);
    for (int16_t& v : table) v = int16_t(std::lround(sigma * Gaussian(rng)));
    cached_sigma = sigma;
  }
  return table;
}

absl::Status Range(double v, double lo, double hi, const char* flag) {
  if (!(v >= lo && v <= hi)) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": ", v, " is outside ", lo, "..", hi));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<DegradationProfile> NamedProfile(const std::string& name) {
  DegradationProfile p;
  p.name = name;
  if (name == "clean") return p;
  if (name == "generative") {
    // Fixed before measuring any translator against it (issue 6); see the header.
    p.target_error_prob = 0.3;
    p.target_error_min_m = 0.03;
    p.target_error_max_m = 0.06;
    p.target_error_ramp_steps = 15;
    p.speed_min = 0.8;
    p.speed_max = 1.25;
    p.blur_sigma_max_px = 1.0;
    p.noise_sigma = 4.0;
    p.color_gain = 0.08;
    p.brightness = 12.0;
    p.jitter_px = 1.5;
    return p;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--profile: unknown profile '", name, "' (known: clean, generative)"));
}

absl::Status ValidateProfile(const DegradationProfile& p) {
  if (absl::Status s = Range(p.target_error_prob, 0, 1, "--plan-error-prob"); !s.ok()) return s;
  if (absl::Status s = Range(p.target_error_min_m, 0, 0.3, "--plan-error-min-m"); !s.ok()) return s;
  if (absl::Status s = Range(p.target_error_max_m, p.target_error_min_m, 0.3, "--plan-error-max-m");
      !s.ok())
    return s;
  if (absl::Status s = Range(p.target_error_ramp_steps, 1, 500, "--plan-error-ramp-steps"); !s.ok())
    return s;
  if (absl::Status s = Range(p.speed_min, 0.25, 4, "--speed-min"); !s.ok()) return s;
  if (absl::Status s = Range(p.speed_max, p.speed_min, 4, "--speed-max"); !s.ok()) return s;
  if (absl::Status s = Range(p.blur_sigma_max_px, 0, 10, "--blur-sigma"); !s.ok()) return s;
  if (absl::Status s = Range(p.noise_sigma, 0, 64, "--noise-sigma"); !s.ok()) return s;
  if (absl::Status s = Range(p.color_gain, 0, 0.5, "--color-gain"); !s.ok()) return s;
  if (absl::Status s = Range(p.brightness, 0, 64, "--brightness"); !s.ok()) return s;
  return Range(p.jitter_px, 0, 16, "--jitter-px");
}

void DegradationFlags::Register(FlagSet& f) {
  set_.target_error_prob = set_.target_error_min_m = set_.target_error_max_m = kUnset;
  set_.target_error_ramp_steps = -1;
  set_.speed_min = set_.speed_max = set_.blur_sigma_max_px = set_.noise_sigma = kUnset;
  set_.color_gain = set_.brightness = set_.jitter_px = kUnset;
  initialised_ = true;
  f.String("profile", &profile_, "oracle degradation profile: clean or generative");
  const std::string d = " (unset: the profile's)";
  f.Double("plan-error-prob", &set_.target_error_prob,
           "probability a cycle's plan is displaced" + d);
  f.Double("plan-error-min-m", &set_.target_error_min_m, "smallest plan displacement, m" + d);
  f.Double("plan-error-max-m", &set_.target_error_max_m, "largest plan displacement, m" + d);
  f.Int("plan-error-ramp-steps", &set_.target_error_ramp_steps,
        "env steps over which the displacement ramps in" + d);
  f.Double("speed-min", &set_.speed_min, "slowest playback, env steps per frame" + d);
  f.Double("speed-max", &set_.speed_max, "fastest playback, env steps per frame" + d);
  f.Double("blur-sigma", &set_.blur_sigma_max_px, "largest Gaussian blur sigma, px" + d);
  f.Double("noise-sigma", &set_.noise_sigma, "pixel noise sigma, 0..255 units" + d);
  f.Double("color-gain", &set_.color_gain, "per-channel gain spread (1 +- g)" + d);
  f.Double("brightness", &set_.brightness, "brightness offset spread, 0..255 units" + d);
  f.Double("jitter-px", &set_.jitter_px, "camera jitter, px per frame" + d);
}

absl::StatusOr<DegradationProfile> DegradationFlags::Resolve() const {
  absl::StatusOr<DegradationProfile> p = NamedProfile(profile_);
  if (!p.ok() || !initialised_) return p;
  auto take = [](double given, double* dst) {
    if (!std::isnan(given)) *dst = given;
  };
  take(set_.target_error_prob, &p->target_error_prob);
  take(set_.target_error_min_m, &p->target_error_min_m);
  take(set_.target_error_max_m, &p->target_error_max_m);
  if (set_.target_error_ramp_steps >= 0) p->target_error_ramp_steps = set_.target_error_ramp_steps;
  take(set_.speed_min, &p->speed_min);
  take(set_.speed_max, &p->speed_max);
  take(set_.blur_sigma_max_px, &p->blur_sigma_max_px);
  take(set_.noise_sigma, &p->noise_sigma);
  take(set_.color_gain, &p->color_gain);
  take(set_.brightness, &p->brightness);
  take(set_.jitter_px, &p->jitter_px);
  if (absl::Status s = ValidateProfile(*p); !s.ok()) return s;
  return p;
}

std::vector<std::string> DegradationFlags::ToArgs(const DegradationProfile& p) {
  auto d = [](double v) { return absl::StrCat(v); };
  return {"--profile",
          p.name,
          "--plan-error-prob",
          d(p.target_error_prob),
          "--plan-error-min-m",
          d(p.target_error_min_m),
          "--plan-error-max-m",
          d(p.target_error_max_m),
          "--plan-error-ramp-steps",
          absl::StrCat(p.target_error_ramp_steps),
          "--speed-min",
          d(p.speed_min),
          "--speed-max",
          d(p.speed_max),
          "--blur-sigma",
          d(p.blur_sigma_max_px),
          "--noise-sigma",
          d(p.noise_sigma),
          "--color-gain",
          d(p.color_gain),
          "--brightness",
          d(p.brightness),
          "--jitter-px",
          d(p.jitter_px)};
}

CycleDegradation DrawCycle(const DegradationProfile& p, Rng& rng) {
  // Every draw is made whatever the profile, so one knob changed leaves the others' streams be.
  CycleDegradation c;
  const double err = rng.Uniform(), mag = rng.Uniform(p.target_error_min_m, p.target_error_max_m);
  const double angle = rng.Uniform(0, 2 * M_PI);
  c.target_error = err < p.target_error_prob;
  if (c.target_error) {
    c.offset_x = mag * std::cos(angle);
    c.offset_y = mag * std::sin(angle);
  }
  c.speed = rng.Uniform(p.speed_min, p.speed_max);
  c.blur_sigma = rng.Uniform(0, p.blur_sigma_max_px);
  for (double& g : c.gain) g = 1.0 + rng.Uniform(-p.color_gain, p.color_gain);
  c.brightness = rng.Uniform(-p.brightness, p.brightness);
  return c;
}

void DegradeFrame(const DegradationProfile& p, const CycleDegradation& c, Rng& rng, Image* frame,
                  Image* mask) {
  const double jx = rng.Uniform(-p.jitter_px, p.jitter_px);
  const double jy = rng.Uniform(-p.jitter_px, p.jitter_px);
  const uint64_t noise_seed = rng.NextU64();
  if (frame->channels != 3 || frame->empty()) return;
  const bool mask_fits = mask != nullptr && mask->width == frame->width &&
                         mask->height == frame->height && mask->channels == 1;
  cv::Mat img(frame->height, frame->width, CV_8UC3, frame->pixels.data());
  const bool photometric = c.gain[0] != 1 || c.gain[1] != 1 || c.gain[2] != 1 || c.brightness != 0;
  if (photometric) {
    for (int y = 0; y < frame->height; ++y) {
      uint8_t* px = frame->row(y);
      const uint8_t* m = mask_fits ? mask->row(y) : nullptr;
      for (int x = 0; x < frame->width; ++x, px += 3) {
        if (m && m[x] == 0) continue;
        for (int ch = 0; ch < 3; ++ch) {
          px[ch] = cv::saturate_cast<uint8_t>(px[ch] * c.gain[ch] + c.brightness);
        }
      }
    }
  }
  if (c.blur_sigma > 0.05) cv::GaussianBlur(img, img, cv::Size(0, 0), c.blur_sigma);
  if (p.noise_sigma > 0) {
    const std::vector<int16_t>& noise = NoiseTable(p.noise_sigma);
    Rng nr(noise_seed);
    uint64_t bits = 0;
    for (size_t i = 0; i < frame->pixels.size(); ++i) {
      if (i % 4 == 0) bits = nr.NextU64();
      uint8_t& v = frame->pixels[i];
      v = cv::saturate_cast<uint8_t>(int(v) + noise[(bits >> (16 * (i % 4))) & 0xFFFF]);
    }
  }
  if (jx != 0 || jy != 0) {
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, jx, 0, 1, jy);
    cv::Mat out;
    cv::warpAffine(img, out, shift, img.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    out.copyTo(img);
    if (mask_fits) {
      cv::Mat m(mask->height, mask->width, CV_8UC1, mask->pixels.data());
      cv::warpAffine(m, out, shift, m.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT);
      out.copyTo(m);
    }
  }
}

}  // namespace vicx
