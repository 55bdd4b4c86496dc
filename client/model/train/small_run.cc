#include "client/model/train/small_run.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <memory>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"

namespace vicx::train {
namespace {

constexpr char kCheckpoint[] = "checkpoint.pt";
constexpr char kLoss[] = "loss.csv";
constexpr size_t kFinalLossSteps = 100;

}  // namespace

absl::StatusOr<SmallRunResult> RunSmallNetwork(
    const SmallRunOptions& o, torch::nn::Module& model, torch::optim::AdamW& opt,
    const std::function<SmallStep(int64_t)>& step_fn,
    const std::function<absl::Status(int64_t)>& at_checkpoint) {
  const std::string ckpt = JoinPath(o.out, kCheckpoint), csv_path = JoinPath(o.out, kLoss);
  ModuleCheckpoint state = o.checkpoint;
  state.step = 0;
  state.seconds = 0;
  if (PathExists(ckpt)) {
    VICX_RETURN_IF_ERROR(LoadModuleCheckpoint(ckpt, o.out, &state, model, opt));
    if (state.step > o.steps) {
      return absl::InvalidArgumentError(
          absl::StrCat("--steps: the checkpoint in '", o.out, "' is already at step ", state.step));
    }
    spdlog::info("{}: resuming from {} at step {}", o.name, ckpt, state.step);
  }
  int64_t step = state.step;
  const double seconds_before = state.seconds;
  VICX_RETURN_IF_ERROR(TrimLossCsv(csv_path, o.csv_header, step));
  for (const auto& [name, header] : o.logs) {
    VICX_RETURN_IF_ERROR(TrimLossCsv(JoinPath(o.out, name), header, step));
  }
  std::unique_ptr<FILE, int (*)(FILE*)> csv(std::fopen(csv_path.c_str(), "a"), &std::fclose);
  if (!csv) return absl::InternalError(absl::StrCat("cannot append to '", csv_path, "'"));

  const int64_t start = step;
  const int64_t end = o.stop_after >= 0 ? std::min(o.steps, step + o.stop_after) : o.steps;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::deque<double> recent;
  model.train();
  while (step < end) {
    const SmallStep s = step_fn(step);
    const double lr = o.schedule.At(step);
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
    opt.zero_grad();
    s.loss.backward();
    opt.step();
    ++step;
    const double loss = s.loss.item<double>();
    if (!std::isfinite(loss)) {
      return absl::InternalError(absl::StrCat("step ", step,
                                              ": the loss diverged; try a lower --lr. The last "
                                              "checkpoint is kept"));
    }
    recent.push_back(loss);
    if (recent.size() > kFinalLossSteps) recent.pop_front();
    std::fprintf(csv.get(), "%lld,%.6f", (long long)step, loss);
    for (double v : s.columns) std::fprintf(csv.get(), ",%.6f", v);
    std::fprintf(csv.get(), ",%.6g,%.1f\n", lr, seconds_before + elapsed());
    if (step % o.log_every == 0 || step == end) {
      const double rate = double(step - start) / std::max(1e-9, elapsed());
      spdlog::info("{} step {}/{} loss {:.4f} lr {:.2e} {:.2f} steps/s", o.name, step, o.steps,
                   loss, lr, rate);
    }
    if (step % o.checkpoint_every == 0 || step == end) {
      if (at_checkpoint) VICX_RETURN_IF_ERROR(at_checkpoint(step));
      std::fflush(csv.get());
      state.step = step;
      state.seconds = seconds_before + elapsed();
      VICX_RETURN_IF_ERROR(SaveModuleCheckpoint(ckpt, state, model, opt));
    }
  }
  SmallRunResult r;
  r.step = step;
  r.seconds = seconds_before + elapsed();
  for (double l : recent) r.final_loss += l / double(recent.size());
  return r;
}

}  // namespace vicx::train
