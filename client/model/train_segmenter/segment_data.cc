#include "client/model/train_segmenter/segment_data.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "client/model/train/training_arms.h"
#include "core/base/file_util.h"
#include "core/base/parallel_runs.h"
#include "core/base/status_macros.h"
#include "core/data/dataset.h"
#include "core/segmenter/arm_segmenter.h"

namespace vicx::train {
namespace {

struct Job {
  std::string dir;
  EpisodeMeta meta;
  size_t first = 0;  // index of its first kept frame
};

// The whole frame's light: per-channel gain and an offset, as a change of exposure or lamp.
void Relight(const AugmentOptions& o, Rng* rng, Image* rgb) {
  double gain[3];
  for (double& g : gain) g = 1.0 + rng->Uniform(-o.light_gain, o.light_gain);
  const double offset = rng->Uniform(-o.light_offset, o.light_offset);
  for (size_t i = 0; i < rgb->pixels.size(); ++i) {
    rgb->pixels[i] = cv::saturate_cast<uint8_t>(rgb->pixels[i] * gain[i % 3] + offset);
  }
}

// Rotates the hue of the robot's pixels and of the rest by two random angles, scales their
// saturation, or (rarely) drops the colour altogether.
void Recolor(const AugmentOptions& o, const Image& mask, Rng* rng, Image* rgb) {
  cv::Mat img(rgb->height, rgb->width, CV_8UC3, rgb->pixels.data());
  if (rng->Uniform() < o.gray_prob) {
    cv::Mat gray;
    cv::cvtColor(img, gray, cv::COLOR_RGB2GRAY);
    cv::cvtColor(gray, img, cv::COLOR_GRAY2RGB);
    return;
  }
  if (rng->Uniform() >= o.recolor_prob) return;
  int shift[2];
  double sat[2];
  for (int r = 0; r < 2; ++r) {
    shift[r] = int(rng->NextU64() % 180);
    sat[r] = rng->Uniform(o.sat_min, o.sat_max);
  }
  cv::Mat hsv;
  cv::cvtColor(img, hsv, cv::COLOR_RGB2HSV);  // 8-bit: hue in 0..179
  for (int y = 0; y < hsv.rows; ++y) {
    uint8_t* p = hsv.ptr<uint8_t>(y);
    const uint8_t* m = mask.row(y);
    for (int x = 0; x < hsv.cols; ++x, p += 3) {
      const int r = m[x] ? 1 : 0;
      p[0] = uint8_t((p[0] + shift[r]) % 180);
      p[1] = cv::saturate_cast<uint8_t>(p[1] * sat[r]);
    }
  }
  cv::cvtColor(hsv, img, cv::COLOR_HSV2RGB);
}

void Jpeg(int quality, Image* rgb) {
  cv::Mat img(rgb->height, rgb->width, CV_8UC3, rgb->pixels.data()), bgr;
  cv::cvtColor(img, bgr, cv::COLOR_RGB2BGR);
  std::vector<uint8_t> bytes;
  cv::imencode(".jpg", bgr, bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
  cv::cvtColor(cv::imdecode(bytes, cv::IMREAD_COLOR), img, cv::COLOR_BGR2RGB);
}

}  // namespace

absl::StatusOr<SegmentData> LoadSegmentData(const std::vector<std::string>& dirs, int frame_stride,
                                            ArmRole role, int threads, const char* flag) {
  if (frame_stride < 1) return absl::InvalidArgumentError("--frame-stride: must be >= 1");
  if (dirs.empty()) return absl::InvalidArgumentError(absl::StrCat(flag, ": no dataset given"));
  std::vector<Job> jobs;
  std::set<std::string> tasks, arms;
  size_t frames = 0;
  for (const std::string& dir : dirs) {
    VICX_ASSIGN_OR_RETURN(DatasetManifest man, ReadManifest(dir));
    for (const EpisodeMeta& e : man.episodes) {
      VICX_RETURN_IF_ERROR(role == ArmRole::kTraining ? CheckTrainingArm(e, flag)
                                                      : CheckValidationArm(e, flag));
      jobs.push_back({dir, e, frames});
      frames += size_t((e.num_frames + frame_stride - 1) / frame_stride);
      tasks.insert(e.task);
      arms.insert(e.embodiment);
    }
  }
  SegmentData data;
  data.frames.resize(frames);
  data.tasks.assign(tasks.begin(), tasks.end());
  data.arms.assign(arms.begin(), arms.end());
  VICX_RETURN_IF_ERROR(ParallelRuns(jobs.size(), threads, [&](size_t j) -> absl::Status {
    VICX_ASSIGN_OR_RETURN(
        Episode ep, ReadEpisode(JoinPath(JoinPath(jobs[j].dir, "episodes"), jobs[j].meta.id)));
    if (!ep.meta.has_rgb || !ep.meta.has_mask) {
      return absl::InvalidArgumentError(
          absl::StrCat(flag, ": episode '", ep.meta.id,
                       "' lacks RGB frames or masks (collect with --rgb, masks on)"));
    }
    size_t k = jobs[j].first;
    for (int i = 0; i < ep.meta.num_frames; i += frame_stride, ++k) {
      SegmentFrame& f = data.frames[k];
      f.task = ep.meta.task;
      f.arm = ep.meta.embodiment;
      VICX_ASSIGN_OR_RETURN(f.rgb, ReadPng(ep.RgbFramePath(i)));
      VICX_ASSIGN_OR_RETURN(f.mask, ReadPng(ep.MaskFramePath(i)));
      if (f.rgb.channels != 3 || f.mask.channels != 1 || f.rgb.width != f.mask.width ||
          f.rgb.height != f.mask.height) {
        return absl::InvalidArgumentError(
            absl::StrCat(flag, ": episode '", ep.meta.id, "' frame ", i,
                         ": the RGB frame and its mask differ in size or channels"));
      }
    }
    return absl::OkStatus();
  }));
  if (data.frames.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": the datasets hold no frames"));
  }
  spdlog::info("segmenter data ({}): {} frames of {} tasks in {} arms", flag, data.frames.size(),
               data.tasks.size(), data.arms.size());
  return data;
}

void AugmentFrame(const SegmentFrame& f, const AugmentOptions& o, Rng* rng, Image* rgb,
                  Image* mask) {
  const double s = std::exp(rng->Uniform(std::log(o.scale_min), std::log(o.scale_max)));
  const int w = std::max(o.crop, int(std::lround(f.rgb.width * s)));
  const int h = std::max(o.crop, int(std::lround(f.rgb.height * s)));
  cv::Mat src(f.rgb.height, f.rgb.width, CV_8UC3, const_cast<uint8_t*>(f.rgb.pixels.data()));
  cv::Mat msrc(f.mask.height, f.mask.width, CV_8UC1, const_cast<uint8_t*>(f.mask.pixels.data()));
  cv::Mat big, mbig;
  cv::resize(src, big, cv::Size(w, h), 0, 0, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::resize(msrc, mbig, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  const int x0 = int(rng->NextU64() % uint64_t(w - o.crop + 1));
  const int y0 = int(rng->NextU64() % uint64_t(h - o.crop + 1));
  const cv::Rect roi(x0, y0, o.crop, o.crop);
  *rgb = Image(o.crop, o.crop, 3);
  *mask = Image(o.crop, o.crop, 1);
  big(roi).copyTo(cv::Mat(o.crop, o.crop, CV_8UC3, rgb->pixels.data()));
  mbig(roi).copyTo(cv::Mat(o.crop, o.crop, CV_8UC1, mask->pixels.data()));
  Recolor(o, *mask, rng, rgb);
  Relight(o, rng, rgb);
  const CycleDegradation c = DrawCycle(o.profile, *rng);
  DegradeFrame(o.profile, c, *rng, rgb, mask);
  if (rng->Uniform() < o.jpeg_prob) {
    Jpeg(o.jpeg_min + int(rng->NextU64() % uint64_t(o.jpeg_max - o.jpeg_min + 1)), rgb);
  }
}

std::vector<float> ChannelsFirstInput(const Image& rgb) {
  const std::vector<float> hwc = ArmSegmenterInput(rgb);
  const size_t n = size_t(rgb.width) * rgb.height;
  std::vector<float> chw(hwc.size());
  for (size_t p = 0; p < n; ++p)
    for (int c = 0; c < 3; ++c) chw[size_t(c) * n + p] = hwc[p * 3 + c];
  return chw;
}

void SampleSegmentBatch(const SegmentData& data, int n, const AugmentOptions& o, Rng* rng,
                        SegmentBatch* out) {
  const size_t px = size_t(o.crop) * o.crop;
  out->n = n;
  out->side = o.crop;
  out->inputs.resize(size_t(n) * 3 * px);
  out->targets.resize(size_t(n) * px);
  Image rgb, mask;
  for (int i = 0; i < n; ++i) {
    const SegmentFrame& f = data.frames[rng->NextU64() % data.frames.size()];
    AugmentFrame(f, o, rng, &rgb, &mask);
    const std::vector<float> x = ChannelsFirstInput(rgb);
    std::copy(x.begin(), x.end(), &out->inputs[size_t(i) * 3 * px]);
    for (size_t p = 0; p < px; ++p)
      out->targets[size_t(i) * px + p] = mask.pixels[p] > 0 ? 1.f : 0.f;
  }
}

}  // namespace vicx::train
