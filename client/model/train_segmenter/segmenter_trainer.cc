#include "client/model/train_segmenter/segmenter_trainer.h"

#include <cmath>
#include <cstdio>
#include <memory>

#include <spdlog/spdlog.h>
#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/model/train/module_checkpoint.h"
#include "client/model/train/schedule.h"
#include "client/model/train/small_run.h"
#include "client/model/train/trainer.h"
#include "client/model/train/trainer_cli.h"
#include "client/model/train_segmenter/segment_data.h"
#include "client/model/train_segmenter/segmenter_module.h"
#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/segmenter/arm_segmenter.h"

namespace vicx::train {
namespace {

using json = nlohmann::json;

constexpr char kVal[] = "val.csv";
constexpr char kValHeader[] = "step,task,iou\n";
constexpr char kCsvHeader[] = "step,loss,bce,dice,lr,seconds\n";
constexpr int64_t kCheckpointVersion = 1;
constexpr int kValBatch = 8;

absl::StatusOr<std::map<std::string, std::string>> RunDefinition(const SegmenterTrainConfig& c) {
  std::map<std::string, std::string> def;
  auto shas = [](const std::vector<std::string>& dirs) -> absl::StatusOr<std::string> {
    std::vector<std::string> out;
    for (const std::string& d : dirs) {
      VICX_ASSIGN_OR_RETURN(std::string sha, Sha256File(JoinPath(d, "manifest.json")));
      out.push_back(sha.substr(0, 16));
    }
    return absl::StrJoin(out, ",");
  };
  VICX_ASSIGN_OR_RETURN(def["data"], shas(c.data));
  def["frame-stride"] = absl::StrCat(c.frame_stride);
  def["batch"] = absl::StrCat(c.batch);
  def["crop"] = absl::StrCat(c.crop);
  def["lr"] = absl::StrFormat("%.6g", c.lr);
  def["weight-decay"] = absl::StrFormat("%.6g", c.weight_decay);
  def["dice-weight"] = absl::StrFormat("%.6g", c.dice_weight);
  def["seed"] = absl::StrCat(c.seed);
  def["augment"] = "recolor";  // the augmentation of segment_data.h, named so a change refuses
  return def;
}

// The validation frames, degraded once with a seed of their own (the same at every checkpoint).
std::vector<SegmentFrame> ValidationFrames(const SegmentData& val, int count,
                                           const DegradationProfile& profile) {
  std::vector<SegmentFrame> out;
  const size_t n = std::min(val.frames.size(), size_t(count));
  for (size_t i = 0; i < n; ++i) {
    SegmentFrame f = val.frames[i * val.frames.size() / n];
    Rng rng(SeedFor(i, "segmenter-validation"));
    const CycleDegradation c = DrawCycle(profile, rng);
    DegradeFrame(profile, c, rng, &f.rgb, &f.mask);
    out.push_back(std::move(f));
  }
  return out;
}

// Mean IoU per task ("all": over every frame) of the module's masks.
std::map<std::string, double> ValidationIoU(ArmSegmenterModule& model,
                                            const std::vector<SegmentFrame>& frames) {
  torch::NoGradGuard no_grad;
  model->eval();
  std::map<std::string, std::pair<double, int>> sums;
  for (size_t b = 0; b < frames.size(); b += kValBatch) {
    const size_t e = std::min(frames.size(), b + kValBatch);
    const int h = frames[b].rgb.height, w = frames[b].rgb.width;
    std::vector<float> x;
    for (size_t i = b; i < e; ++i) {
      const std::vector<float> xi = ChannelsFirstInput(frames[i].rgb);
      x.insert(x.end(), xi.begin(), xi.end());
    }
    const torch::Tensor logits =
        UpsampleLogits(model->forward(torch::from_blob(x.data(), {int64_t(e - b), 3, h, w})), h, w)
            .contiguous();
    const float* l = logits.data_ptr<float>();
    for (size_t i = b; i < e; ++i) {
      Image mask(w, h, 1);
      for (size_t p = 0; p < mask.pixels.size(); ++p)
        mask.pixels[p] = l[(i - b) * mask.pixels.size() + p] > 0 ? 255 : 0;
      const double iou = MaskIoU(mask, frames[i].mask);
      for (const std::string& key : {frames[i].task, std::string("all")}) {
        sums[key].first += iou;
        sums[key].second += 1;
      }
    }
  }
  model->train();
  std::map<std::string, double> out;
  for (const auto& [task, s] : sums) out[task] = s.first / s.second;
  return out;
}

absl::Status Export(const SegmenterTrainConfig& c, ArmSegmenterModule& model,
                    const SegmentData& data, const SegmenterTrainSummary& sum) {
  const std::map<std::string, std::string> meta{{"format", kArmSegmenterFormat},
                                                {"version", "1"},
                                                {"steps", absl::StrCat(sum.step)},
                                                {"git_revision", GitRevision()}};
  VICX_ASSIGN_OR_RETURN(std::string bytes, EncodeSafetensors(model->Export(), meta));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(c.out, kArmSegmenterWeightsFile), bytes));
  VICX_ASSIGN_OR_RETURN(auto def, RunDefinition(c));
  json j;
  j["format"] = kArmSegmenterFormat;
  j["weights_sha256"] = Sha256Hex(bytes);
  j["definition"] = def;
  j["data"] = c.data;
  j["val"] = c.val;
  j["arms"] = data.arms;
  j["tasks"] = data.tasks;
  j["frames"] = data.frames.size();
  j["steps"] = sum.step;
  j["final_loss"] = sum.final_loss;
  j["val_iou"] = sum.val_iou;
  j["train_seconds"] = sum.seconds;
  j["threads"] = c.threads;
  j["git_revision"] = GitRevision();
  return WriteFileAtomic(JoinPath(c.out, kArmSegmenterJson), j.dump(1) + "\n");
}

}  // namespace

absl::Status ValidateSegmenterTrainConfig(const SegmenterTrainConfig& c) {
  if (c.data.empty()) return absl::InvalidArgumentError("--data: required (one or more datasets)");
  if (c.out.empty()) return absl::InvalidArgumentError("--out: required");
  VICX_RETURN_IF_ERROR(FlagWithin("frame-stride", c.frame_stride, 1, 1000));
  VICX_RETURN_IF_ERROR(FlagWithin("batch", c.batch, 1, 1024));
  VICX_RETURN_IF_ERROR(FlagWithin("crop", c.crop, 32, 224));
  if (c.crop % 8 != 0) return absl::InvalidArgumentError("--crop: must be a multiple of 8");
  VICX_RETURN_IF_ERROR(FlagWithin("steps", double(c.steps), 1, 1e9));
  VICX_RETURN_IF_ERROR(FlagWithin("lr", c.lr, 1e-7, 1));
  VICX_RETURN_IF_ERROR(FlagWithin("weight-decay", c.weight_decay, 0, 1));
  VICX_RETURN_IF_ERROR(FlagWithin("dice-weight", c.dice_weight, 0, 100));
  VICX_RETURN_IF_ERROR(FlagWithin("val-frames", c.val_frames, 1, 1e6));
  VICX_RETURN_IF_ERROR(FlagWithin("threads", c.threads, 1, 256));
  VICX_RETURN_IF_ERROR(FlagWithin("log-every", c.log_every, 1, 1e9));
  VICX_RETURN_IF_ERROR(FlagWithin("checkpoint-every", c.checkpoint_every, 1, 1e9));
  return absl::OkStatus();
}

absl::StatusOr<SegmenterTrainSummary> RunSegmenterTraining(const SegmenterTrainConfig& c) {
  VICX_RETURN_IF_ERROR(ValidateSegmenterTrainConfig(c));
  torch::set_num_threads(c.threads);
  VICX_ASSIGN_OR_RETURN(auto def, RunDefinition(c));
  VICX_RETURN_IF_ERROR(MakeDirs(c.out));
  VICX_ASSIGN_OR_RETURN(FileLock lock, FileLock::Acquire(JoinPath(c.out, ".lock")));
  VICX_ASSIGN_OR_RETURN(SegmentData data, LoadSegmentData(c.data, c.frame_stride,
                                                          ArmRole::kTraining, c.threads, "--data"));
  AugmentOptions aug;
  aug.crop = c.crop;
  VICX_ASSIGN_OR_RETURN(aug.profile, NamedProfile("generative"));
  std::vector<SegmentFrame> val_frames;
  if (!c.val.empty()) {
    VICX_ASSIGN_OR_RETURN(
        SegmentData val,
        LoadSegmentData(c.val, c.frame_stride, ArmRole::kValidation, c.threads, "--val"));
    val_frames = ValidationFrames(val, c.val_frames, aug.profile);
  }
  torch::manual_seed(c.seed);
  ArmSegmenterModule model;
  torch::optim::AdamW opt(model->parameters(),
                          torch::optim::AdamWOptions(c.lr).weight_decay(c.weight_decay));
  const std::string val_path = JoinPath(c.out, kVal);
  SegmenterTrainSummary sum;
  SmallRunOptions run;
  run.name = "segmenter";
  run.out = c.out;
  run.checkpoint = {kCheckpointVersion, def, 0, 0};
  run.csv_header = kCsvHeader;
  run.logs = {{kVal, kValHeader}};
  run.steps = c.steps;
  run.stop_after = c.stop_after;
  run.log_every = c.log_every;
  run.checkpoint_every = c.checkpoint_every;
  run.schedule = LrSchedule{c.lr, c.steps, 0.05, 0.05};
  SegmentBatch batch;
  auto step_fn = [&](int64_t step) {
    Rng rng(SeedFor(c.seed + uint64_t(step), "segmenter-batch"));
    SampleSegmentBatch(data, c.batch, aug, &rng, &batch);
    const int64_t n = batch.n, s = batch.side;
    const torch::Tensor x = torch::from_blob(batch.inputs.data(), {n, 3, s, s});
    const torch::Tensor target = torch::from_blob(batch.targets.data(), {n, 1, s, s});
    const torch::Tensor logits = UpsampleLogits(model->forward(x), s, s);
    const torch::Tensor bce = torch::binary_cross_entropy_with_logits(logits, target);
    const torch::Tensor p = torch::sigmoid(logits);
    const torch::Tensor dice =
        1 - (2 * (p * target).sum({1, 2, 3}) + 1) / (p.sum({1, 2, 3}) + target.sum({1, 2, 3}) + 1);
    return SmallStep{bce + c.dice_weight * dice.mean(),
                     {bce.item<double>(), dice.mean().item<double>()}};
  };
  auto validate = [&](int64_t step) -> absl::Status {
    if (val_frames.empty()) return absl::OkStatus();
    sum.val_iou = ValidationIoU(model, val_frames);
    std::unique_ptr<FILE, int (*)(FILE*)> csv(std::fopen(val_path.c_str(), "a"), &std::fclose);
    if (!csv) return absl::InternalError(absl::StrCat("cannot append to '", val_path, "'"));
    for (const auto& [task, iou] : sum.val_iou)
      std::fprintf(csv.get(), "%lld,%s,%.5f\n", (long long)step, task.c_str(), iou);
    spdlog::info("segmenter step {}: validation IoU {:.4f}", step, sum.val_iou["all"]);
    return absl::OkStatus();
  };
  VICX_ASSIGN_OR_RETURN(const SmallRunResult r,
                        RunSmallNetwork(run, *model, opt, step_fn, validate));
  const int64_t step = r.step;
  sum.step = step;
  sum.seconds = r.seconds;
  sum.final_loss = r.final_loss;
  if (step == c.steps) {
    if (!val_frames.empty() && sum.val_iou.empty()) sum.val_iou = ValidationIoU(model, val_frames);
    VICX_RETURN_IF_ERROR(Export(c, model, data, sum));
    sum.complete = true;
    spdlog::info("segmenter: done, {} steps in {:.0f} s; {} in {}", step, sum.seconds,
                 kArmSegmenterWeightsFile, c.out);
  }
  return sum;
}

}  // namespace vicx::train
