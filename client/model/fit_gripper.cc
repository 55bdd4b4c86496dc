#include "client/model/fit_gripper.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <memory>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/base/file_util.h"
#include "core/base/progress.h"
#include "core/base/rng.h"
#include "core/base/status_macros.h"
#include "core/calibration/calibration.h"
#include "core/data/dataset.h"
#include "core/encoders/encoder.h"
#include "core/v2t/model.h"
#include "sim/expert_rollout.h"
#include "sim/renderer.h"
#include "sim/state_tracker.h"

namespace vicx {
namespace {

// Crops and the openings recorded with them.
struct Samples {
  int dim = 0;
  std::vector<std::vector<float>> crops;
  std::vector<float> openings;
  int64_t skipped = 0;
  int64_t size() const { return int64_t(openings.size()); }
};

struct Dataset {
  std::string dir;
  DatasetManifest manifest;
};

absl::StatusOr<std::vector<Dataset>> OpenDatasets(const std::vector<std::string>& dirs,
                                                  const std::string& flag) {
  std::vector<Dataset> out;
  for (const std::string& d : dirs) {
    VICX_ASSIGN_OR_RETURN(DatasetManifest m, ReadManifest(d));
    if (m.episodes.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(flag, ": '", d, "' holds no episode"));
    }
    if (!out.empty() && (m.camera != out[0].manifest.camera || m.width != out[0].manifest.width ||
                         m.height != out[0].manifest.height)) {
      return absl::InvalidArgumentError(
          absl::StrCat(flag, ": '", d, "' is ", m.camera, " ", m.width, "x", m.height, " but '",
                       out[0].dir, "' is ", out[0].manifest.camera, " ", out[0].manifest.width, "x",
                       out[0].manifest.height, " (one camera and frame size per head)"));
    }
    out.push_back({d, std::move(m)});
  }
  return out;
}

// `masks`: the model's encoder reads masks, so its head is fed what the encoder is.
absl::Status Gather(const std::vector<Dataset>& datasets, const calib::GripperHead& head,
                    const FitGripperOptions& o, bool masks, Rng& rng, Samples* out) {
  out->dim = head.crop_width * head.crop_height;
  int64_t episodes = 0;
  for (const Dataset& d : datasets) episodes += int64_t(d.manifest.episodes.size());
  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("fit-gripper", episodes, 0);
  for (const Dataset& d : datasets) {
    for (const EpisodeMeta& e : d.manifest.episodes) {
      VICX_ASSIGN_OR_RETURN(Episode ep, ReadEpisode(JoinPath(JoinPath(d.dir, "episodes"), e.id)));
      int read = 0;
      for (int i = 0; i < ep.meta.num_frames; i += o.stride) {
        VICX_ASSIGN_OR_RETURN(Image img, ReadModelFrame(ep, i, masks));
        const RobotState& s = ep.states[size_t(i)];
        std::array<double, 3> hand;
        for (int k = 0; k < 3; ++k) hand[k] = s[k] + rng.Uniform(-o.jitter_m, o.jitter_m);
        std::optional<std::vector<float>> crop = calib::GripperCrop(head, img, hand);
        if (!crop) {
          ++out->skipped;
          continue;
        }
        out->crops.push_back(std::move(*crop));
        out->openings.push_back(s[3]);
        ++read;
      }
      if (progress) progress->Advance(1, read);
    }
  }
  if (progress) progress->Finish();
  return absl::OkStatus();
}

// Ridge regression with an unpenalised bias, accumulated in double over row blocks.
void FitRidge(const Samples& s, double ridge, calib::GripperHead* head) {
  const int d = s.dim;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(d + 1, d + 1);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(d + 1);
  constexpr int64_t kBlock = 4096;
  for (int64_t r0 = 0; r0 < s.size(); r0 += kBlock) {
    const int64_t n = std::min(kBlock, s.size() - r0);
    Eigen::MatrixXd x(n, d + 1);
    for (int64_t r = 0; r < n; ++r) {
      for (int c = 0; c < d; ++c) x(r, c) = s.crops[size_t(r0 + r)][size_t(c)];
      x(r, d) = 1.0;
    }
    const Eigen::Map<const Eigen::VectorXf> y(s.openings.data() + r0, n);
    a.noalias() += x.transpose() * x;
    b.noalias() += x.transpose() * y.cast<double>();
  }
  for (int c = 0; c < d; ++c) a(c, c) += ridge;
  const Eigen::VectorXd w = a.ldlt().solve(b);
  head->weights.resize(size_t(d));
  for (int c = 0; c < d; ++c) head->weights[size_t(c)] = float(w(c));
  head->bias = w(d);
}

GripperScore Score(const calib::GripperHead& head, const Samples& s, std::string name) {
  GripperScore out;
  out.datasets = std::move(name);
  out.frames = s.size();
  out.skipped = s.skipped;
  const double close_below = sim::TrackerOptions{}.close_below;
  double abs_sum = 0;
  int64_t agree = 0;
  for (int64_t r = 0; r < s.size(); ++r) {
    const double y = calib::GripperOpeningOfCrop(head, s.crops[size_t(r)]);
    abs_sum += std::abs(y - s.openings[size_t(r)]);
    agree += (y < close_below) == (s.openings[size_t(r)] < close_below);
  }
  if (s.size() > 0) {
    out.mean_abs = abs_sum / double(s.size());
    out.decision_agreement = double(agree) / double(s.size());
  }
  return out;
}

}  // namespace

absl::StatusOr<GripperFit> FitGripper(const FitGripperOptions& o) {
  if (o.datasets.empty()) return absl::InvalidArgumentError("--datasets: at least one is needed");
  if (o.stride < 1 || o.stride > 1000)
    return absl::InvalidArgumentError("--stride: must be within 1..1000");
  if (!(o.jitter_m >= 0 && o.jitter_m <= 0.1))
    return absl::InvalidArgumentError("--jitter-mm: must be within 0..100");
  if (!(o.ridge > 0 && std::isfinite(o.ridge)))
    return absl::InvalidArgumentError("--ridge: must be a positive number");
  // The model must be one (its calibration readable) before any frame is read; its gate stays.
  VICX_ASSIGN_OR_RETURN(const v2t::ModelMeta meta,
                        v2t::ReadModelJson(JoinPath(o.model_dir, v2t::kModelJson)));
  VICX_ASSIGN_OR_RETURN(const std::unique_ptr<ImageEncoder> encoder,
                        MakeEncoderFor(meta.encoder_id));
  const bool masks = encoder->reads_mask();
  VICX_ASSIGN_OR_RETURN(calib::Calibration calibration, calib::ReadCalibration(o.model_dir));
  VICX_ASSIGN_OR_RETURN(std::vector<Dataset> fit_sets, OpenDatasets(o.datasets, "--datasets"));
  std::vector<Dataset> val_sets;
  if (!o.val_datasets.empty()) {
    VICX_ASSIGN_OR_RETURN(val_sets, OpenDatasets(o.val_datasets, "--val"));
  }
  const DatasetManifest& first = fit_sets[0].manifest;

  GripperFit fit;
  calib::GripperHead& head = fit.head;
  head.enabled = true;
  head.image_width = first.width;
  head.image_height = first.height;
  // GripperHead's default geometry is for frames of sim's default render size; the hand covers
  // proportionally fewer pixels in smaller frames.
  const double scale = double(first.height) / double(sim::kDefaultRenderSize);
  for (int* g : {&head.search_half_width, &head.search_above, &head.search_below, &head.crop_width,
                 &head.crop_height}) {
    *g = std::max(2, int(std::lround(*g * scale)));
  }
  VICX_ASSIGN_OR_RETURN(head.camera, DatasetCamera(first));

  Rng rng(o.seed);
  Samples train;
  VICX_RETURN_IF_ERROR(Gather(fit_sets, head, o, masks, rng, &train));
  if (train.size() < int64_t(head.crop_width) * head.crop_height) {
    return absl::FailedPreconditionError(absl::StrCat(
        "--datasets: only ", train.size(), " frames with a hand found (", train.skipped,
        " without): too few to fit ", head.crop_width * head.crop_height, " weights"));
  }
  FitRidge(train, o.ridge, &head);
  fit.fit = Score(head, train, absl::StrJoin(o.datasets, ","));
  for (const Dataset& d : val_sets) {
    Samples val;
    VICX_RETURN_IF_ERROR(Gather({d}, head, o, masks, rng, &val));
    fit.val.push_back(Score(head, val, d.dir));
  }
  head.calibration = absl::StrFormat(
      "vicx fit-gripper: ridge %g on %lld frames (every %d-th) of %s, crop centres jittered by "
      "up to %g mm; fit mean abs %.4f",
      o.ridge, (long long)train.size(), o.stride, absl::StrJoin(o.datasets, ","), o.jitter_m * 1000,
      fit.fit.mean_abs);
  if (o.write) {
    calibration.gripper = head;
    VICX_RETURN_IF_ERROR(calib::WriteCalibration(o.model_dir, calibration));
  }
  return fit;
}

}  // namespace vicx
