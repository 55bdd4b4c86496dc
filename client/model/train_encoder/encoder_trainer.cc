#include "client/model/train_encoder/encoder_trainer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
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

constexpr char kCheckpoint[] = "checkpoint.pt";
constexpr char kLoss[] = "loss.csv";
constexpr char kCsvHeader[] = "step,loss,l1,lr,seconds\n";
constexpr int64_t kCheckpointVersion = 1;
constexpr int kFinalLossSteps = 100;  // the final loss is the mean of the last this many steps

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
  const std::string ckpt = JoinPath(c.out, kCheckpoint), csv_path = JoinPath(c.out, kLoss);
  ModuleCheckpoint state{kCheckpointVersion, def, 0, 0};
  if (PathExists(ckpt)) {
    VICX_RETURN_IF_ERROR(LoadModuleCheckpoint(ckpt, c.out, &state, *model, opt));
    if (state.step > c.steps) {
      return absl::InvalidArgumentError(
          absl::StrCat("--steps: the checkpoint in '", c.out, "' is already at step ", state.step));
    }
    spdlog::info("encoder: resuming from {} at step {}", ckpt, state.step);
  }
  int64_t step = state.step;
  const double seconds_before = state.seconds;
  VICX_RETURN_IF_ERROR(TrimLossCsv(csv_path, kCsvHeader, step));
  std::unique_ptr<FILE, int (*)(FILE*)> csv(std::fopen(csv_path.c_str(), "a"), &std::fclose);
  if (!csv) return absl::InternalError(absl::StrCat("cannot append to '", csv_path, "'"));

  const LrSchedule schedule{c.lr, c.steps, 0.05, 0.1};
  const int64_t start = step;
  const int64_t end = c.stop_after >= 0 ? std::min(c.steps, step + c.stop_after) : c.steps;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  PairBatch batch;
  std::deque<double> recent;  // the last kFinalLossSteps losses: the run's final loss
  model->train();
  while (step < end) {
    Rng rng(SeedFor(c.seed + uint64_t(step), "pose-cnn-batch"));
    SamplePairs(data, c.pairs, &rng, &batch);
    const int64_t n = 2 * int64_t(batch.pairs);
    const torch::Tensor x =
        torch::from_blob(batch.inputs.data(), {n, 1, kPoseCnnInput, kPoseCnnInput});
    const torch::Tensor target =
        torch::from_blob(batch.targets.data(), {n, 1, kPoseCnnOutput, kPoseCnnOutput});
    const torch::Tensor logits = model->forward(x);
    const torch::Tensor loss_t = torch::binary_cross_entropy_with_logits(logits, target);
    const double lr = schedule.At(step);
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
    opt.zero_grad();
    loss_t.backward();
    opt.step();
    ++step;
    const double loss = loss_t.item<double>();
    if (!std::isfinite(loss)) {
      return absl::InternalError(absl::StrCat("step ", step,
                                              ": the loss diverged; try a lower --lr. The last "
                                              "checkpoint is kept"));
    }
    // Mean absolute coverage error: what the silhouette features inherit.
    const double l1 = (torch::sigmoid(logits.detach()) - target).abs().mean().item<double>();
    recent.push_back(loss);
    if (recent.size() > size_t(kFinalLossSteps)) recent.pop_front();
    std::fprintf(csv.get(), "%lld,%.6f,%.6f,%.6g,%.1f\n", (long long)step, loss, l1, lr,
                 seconds_before + elapsed());
    if (step % c.log_every == 0 || step == end) {
      const double rate = double(step - start) / std::max(1e-9, elapsed());
      spdlog::info("encoder step {}/{} loss {:.4f} coverage error {:.4f} lr {:.2e} {:.2f} steps/s",
                   step, c.steps, loss, l1, lr, rate);
    }
    if (step % c.checkpoint_every == 0 || step == end) {
      std::fflush(csv.get());
      state.step = step;
      state.seconds = seconds_before + elapsed();
      VICX_RETURN_IF_ERROR(SaveModuleCheckpoint(ckpt, state, *model, opt));
    }
  }
  EncoderTrainSummary sum;
  sum.step = step;
  sum.seconds = seconds_before + elapsed();
  for (double l : recent) sum.final_loss += l / double(recent.size());
  if (step == c.steps) {
    VICX_RETURN_IF_ERROR(Export(c, model, data, step, sum.final_loss, sum.seconds));
    sum.complete = true;
    spdlog::info("encoder: done, {} steps in {:.0f} s; {} in {}", step, sum.seconds,
                 kEncoderWeightsFile, c.out);
  }
  return sum;
}

}  // namespace vicx::train
