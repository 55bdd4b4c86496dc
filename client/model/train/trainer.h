// The V2T-ICON training run: store in, model.safetensors + model.json out (`vicx-train`).
//
// A run is defined by its store and hyper-parameters, and lives in one output directory that
// it locks: the neighbour cache, `checkpoint.pt` (written atomically every few hundred steps
// and at the end), `loss.csv` and `loss.png`, and finally the exported model. Rerunning the
// same command on the same directory resumes from the checkpoint, continuing the same random
// stream, so an interrupted run ends where an uninterrupted one would; a larger --steps extends
// a finished run. A run whose definition differs from the checkpoint's is refused, naming the
// flag. This header is free of LibTorch so that the command-line front end compiles quickly.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/v2t/model.h"

namespace vicx::train {

inline constexpr char kCheckpointFile[] = "checkpoint.pt";
inline constexpr char kLossCsv[] = "loss.csv";
inline constexpr char kLossPng[] = "loss.png";
inline constexpr char kWeightsFile[] = "model.safetensors";

struct TrainConfig {
  std::string store;  // reference store directory
  std::string out;    // output directory
  std::string preset = "cpu";
  v2t::Architecture arch;  // image_dim is taken from the store
  int batch = 16;
  int64_t steps = 3000;
  double lr = 1e-3;
  double weight_decay = 0.01;
  double warmup_frac = 0.1;
  double full_refs_prob = 0.5;
  // Augmented views of the store (same frames, arm grown or shrunk; see data.h) and the chance
  // that a window is drawn from one of them.
  std::vector<std::string> augment_stores;
  double augment_prob = 0.5;
  // The chance that a window drawn from a view takes its references from the view's own arm
  // (its other episodes) instead of the main store: in-context learning from a new arm's own
  // references, not only transfer from the canonical arm's.
  double own_refs_prob = 0;
  // Shifted windows (see data.h): the chance a window is shifted and the largest shift in
  // encoder grid cells.
  double shift_prob = 0;
  int shift_cells = 2;
  double grad_clip = 1.0;
  uint64_t seed = 0;
  int threads = 2;
  int log_every = 50;
  int checkpoint_every = 200;
  bool progress = true;
  // Stop after this many steps in this invocation (checkpointing first), as an interruption
  // would; -1: run to --steps. For testing resume.
  int64_t stop_after = -1;
};

// Sets the preset's architecture and optimisation fields: "paper" (the paper's GPU recipe) or
// "cpu" (a smaller model that trains in reasonable time on a few CPU cores).
absl::Status ApplyPreset(const std::string& name, TrainConfig* config);

// Range checks; errors name the flag.
absl::Status ValidateTrainConfig(const TrainConfig& config);

// What makes two invocations the same run: flag name -> value text. `steps` is not part of it
// (a finished run may be extended), nor are threads, logging and checkpoint cadence.
std::map<std::string, std::string> RunDefinition(const TrainConfig& config,
                                                 const std::string& store_key);

struct TrainSummary {
  int64_t start_step = 0;       // where this invocation began (> 0 after a resume)
  int64_t step = 0;             // steps completed
  bool complete = false;        // step == steps and the model was exported
  double final_loss = 0;        // mean total loss of the last 50 steps
  double seconds = 0;           // training time over all invocations
  double steps_per_second = 0;  // this invocation
};

absl::StatusOr<TrainSummary> RunTraining(const TrainConfig& config);

// The source revision the binary was configured from ("unknown" outside a git checkout).
const char* GitRevision();

}  // namespace vicx::train
