// The optimisation loop of a small network's training run (the pose encoder's, the arm
// segmenter's): what is trained on and how its loss is computed is the caller's; the rest is
// here. It resumes from the run directory's checkpoint (refusing one of another definition, or
// past --steps), trims loss.csv to it and appends one row a step, follows the warmup + cosine
// schedule with one AdamW step a batch, stops on a diverged loss with the last checkpoint kept,
// logs progress, and checkpoints every so many steps and where an invocation ends. Batches are
// the caller's to draw from (seed, step), so a resumed run draws what an uninterrupted one would.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "absl/status/statusor.h"
#include "client/model/train/module_checkpoint.h"
#include "client/model/train/schedule.h"

namespace vicx::train {

struct SmallRunOptions {
  std::string name;             // in log lines ("encoder")
  std::string out;              // the run directory: checkpoint.pt and loss.csv
  ModuleCheckpoint checkpoint;  // its version and the run's definition
  // loss.csv's header: "step,loss," then the names of the step's extra columns, then
  // ",lr,seconds".
  std::string csv_header;
  // Other logs in the run directory (file name, header) the caller appends to by step: trimmed
  // to the checkpoint on resume, as loss.csv is.
  std::vector<std::pair<std::string, std::string>> logs;
  int64_t steps = 1;
  int64_t stop_after = -1;  // steps in this invocation (-1: to the end)
  int log_every = 50, checkpoint_every = 250;
  LrSchedule schedule;
};

// One step's loss (the driver runs backward and the optimizer) and its extra loss.csv columns.
struct SmallStep {
  torch::Tensor loss;
  std::vector<double> columns;
};

struct SmallRunResult {
  int64_t step = 0;
  double seconds = 0;     // over every invocation of the run
  double final_loss = 0;  // mean over the last 100 steps of this invocation
};

// `step_fn(step)` computes step `step`'s loss (0-based); `at_checkpoint(step)`, when given, runs
// before each checkpoint is written (e.g. a validation).
absl::StatusOr<SmallRunResult> RunSmallNetwork(
    const SmallRunOptions& o, torch::nn::Module& model, torch::optim::AdamW& opt,
    const std::function<SmallStep(int64_t)>& step_fn,
    const std::function<absl::Status(int64_t)>& at_checkpoint = nullptr);

}  // namespace vicx::train
