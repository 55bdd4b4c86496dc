#include "client/model/train_encoder/encoder_trainer.h"

#include <cmath>
#include <map>
#include <memory>
#include <sstream>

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
#include "client/model/train_encoder/pair_data.h"
#include "client/model/train_encoder/pose_cnn_module.h"
#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/encoders/pose_cnn.h"

namespace vicx::train {
namespace {

using json = nlohmann::json;

constexpr char kCsvHeader[] = "step,loss,l1,lr,seconds\n";
constexpr int64_t kCheckpointVersion = 1;

// Everything that makes two invocations the same run (--steps may grow; threads and logging
// do not change what is computed).
absl::StatusOr<std::map<std::string, std::string>> RunDefinition(const EncoderTrainConfig& c) {
  std::map<std::string, std::string> def;
  std::vector<std::string> shas;
  for (const std::string& d : c.data) {
    VICX_ASSIGN_OR_RETURN(std::string sha, Sha256File(JoinPath(d, "manifest.json")));
    shas.push_back(sha.substr(0, 16));
  }
  def["data"] = absl::StrJoin(shas, ",");
  def["frame-stride"] = absl::StrCat(c.frame_stride);
  def["pairs"] = absl::StrCat(c.pairs);
  def["lr"] = absl::StrFormat("%.6g", c.lr);
  def["weight-decay"] = absl::StrFormat("%.6g", c.weight_decay);
  def["seed"] = absl::StrCat(c.seed);
  return def;
}

absl::Status Export(const EncoderTrainConfig& c, PoseCnnModule& model, const PairData& data,
                    int64_t steps, double final_loss, double seconds) {
  std::map<std::string, std::string> meta{{"format", kPoseCnnFormat},
                                          {"version", "1"},
                                          {"steps", absl::StrCat(steps)},
                                          {"git_revision", GitRevision()}};
  const std::vector<NamedTensor> tensors = model->Export();
  VICX_ASSIGN_OR_RETURN(std::string bytes, EncodeSafetensors(tensors, meta));
  const std::string weights = JoinPath(c.out, kEncoderWeightsFile);
  VICX_RETURN_IF_ERROR(WriteFileAtomic(weights, bytes));
  VICX_ASSIGN_OR_RETURN(auto def, RunDefinition(c));
  json j;
  j["format"] = kPoseCnnFormat;
  j["weights_sha256"] = Sha256Hex(bytes);
  j["definition"] = def;
  j["data"] = c.data;
  j["arms"] = data.arms;
  j["rollouts"] = data.rollouts.size();
  j["frames"] = data.rows;
  j["steps"] = steps;
  j["final_loss"] = final_loss;
  j["train_seconds"] = seconds;
  j["threads"] = c.threads;
  j["git_revision"] = GitRevision();
  return WriteFileAtomic(JoinPath(c.out, kEncoderJson), j.dump(1) + "\n");
}

}  // namespace

absl::Status ValidateEncoderTrainConfig(const EncoderTrainConfig& c) {
  if (c.data.empty()) return absl::InvalidArgumentError("--data: required (one or more datasets)");
  if (c.out.empty()) return absl::InvalidArgumentError("--out: required");
  VICX_RETURN_IF_ERROR(FlagWithin("frame-stride", c.frame_stride, 1, 1000));
  VICX_RETURN_IF_ERROR(FlagWithin("pairs", c.pairs, 1, 4096));
  VICX_RETURN_IF_ERROR(FlagWithin("steps", double(c.steps), 1, 1e9));
  VICX_RETURN_IF_ERROR(FlagWithin("lr", c.lr, 1e-7, 1));
  VICX_RETURN_IF_ERROR(FlagWithin("weight-decay", c.weight_decay, 0, 1));
  VICX_RETURN_IF_ERROR(FlagWithin("threads", c.threads, 1, 256));
  VICX_RETURN_IF_ERROR(FlagWithin("log-every", c.log_every, 1, 1e9));
  VICX_RETURN_IF_ERROR(FlagWithin("checkpoint-every", c.checkpoint_every, 1, 1e9));
  return absl::OkStatus();
}

absl::StatusOr<EncoderTrainSummary> RunEncoderTraining(const EncoderTrainConfig& c) {
  VICX_RETURN_IF_ERROR(ValidateEncoderTrainConfig(c));
  torch::set_num_threads(c.threads);
  VICX_ASSIGN_OR_RETURN(auto def, RunDefinition(c));
  VICX_RETURN_IF_ERROR(MakeDirs(c.out));
  // One run per directory: a second invocation on the same --out is refused while one runs.
  VICX_ASSIGN_OR_RETURN(FileLock lock, FileLock::Acquire(JoinPath(c.out, ".lock")));
  VICX_ASSIGN_OR_RETURN(PairData data, LoadPairData(c.data, c.frame_stride, c.threads));
  torch::manual_seed(c.seed);
  PoseCnnModule model;
  torch::optim::AdamW opt(model->parameters(),
                          torch::optim::AdamWOptions(c.lr).weight_decay(c.weight_decay));
  SmallRunOptions run;
  run.name = "encoder";
  run.out = c.out;
  run.checkpoint = {kCheckpointVersion, def, 0, 0};
  run.csv_header = kCsvHeader;
  run.steps = c.steps;
  run.stop_after = c.stop_after;
  run.log_every = c.log_every;
  run.checkpoint_every = c.checkpoint_every;
  run.schedule = LrSchedule{c.lr, c.steps, 0.05, 0.1};
  PairBatch batch;
  auto step_fn = [&](int64_t step) {
    Rng rng(SeedFor(c.seed + uint64_t(step), "pose-cnn-batch"));
    SamplePairs(data, c.pairs, &rng, &batch);
    const int64_t n = 2 * int64_t(batch.pairs);
    const torch::Tensor x =
        torch::from_blob(batch.inputs.data(), {n, 1, kPoseCnnInput, kPoseCnnInput});
    const torch::Tensor target =
        torch::from_blob(batch.targets.data(), {n, 1, kPoseCnnOutput, kPoseCnnOutput});
    const torch::Tensor logits = model->forward(x);
    // Mean absolute coverage error: what the silhouette features inherit.
    const double l1 = (torch::sigmoid(logits.detach()) - target).abs().mean().item<double>();
    return SmallStep{torch::binary_cross_entropy_with_logits(logits, target), {l1}};
  };
  VICX_ASSIGN_OR_RETURN(const SmallRunResult r, RunSmallNetwork(run, *model, opt, step_fn));
  const int64_t step = r.step;
  EncoderTrainSummary sum;
  sum.step = step;
  sum.seconds = r.seconds;
  sum.final_loss = r.final_loss;
  if (step == c.steps) {
    VICX_RETURN_IF_ERROR(Export(c, model, data, step, sum.final_loss, sum.seconds));
    sum.complete = true;
    spdlog::info("encoder: done, {} steps in {:.0f} s; {} in {}", step, sum.seconds,
                 kEncoderWeightsFile, c.out);
  }
  return sum;
}

}  // namespace vicx::train
