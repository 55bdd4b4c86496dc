// The arm segmenter's training run (`vicx-train-segmenter`): full-scene datasets in, the frozen
// weights file out (core/segmenter/arm_segmenter.h).
//
// The loss is the binary cross-entropy of the network's logits, resized to the crop's size, with
// the exact robot mask, plus `dice_weight` times the soft Dice loss, which keeps the thin links
// (a few per cent of the pixels) from being outvoted by the background. Each step draws
// `batch` augmented crops (segment_data.h).
//
// Validation frames (--val, validation arms only) are segmented whole, after the generative
// degradations drawn from a fixed seed per frame, at every checkpoint; their mean mask IoU per
// task goes to val.csv and, at the end, into segmenter.json. Nothing is chosen from them
// automatically: they are what the run's settings were judged on.
//
// A run lives in its --out directory, which it locks: `checkpoint.pt` (atomically, every
// --checkpoint-every steps and at the end), `loss.csv`, `val.csv`, and when done
// `segmenter.safetensors` + `segmenter.json`. Rerunning the same command resumes; a checkpoint
// of a run defined otherwise is refused, naming the flag. Batches are drawn from a generator
// seeded by (--seed, step), so a resumed run draws what an uninterrupted one would.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace vicx::train {

struct SegmenterTrainConfig {
  std::vector<std::string> data;  // full-scene datasets of training arms (RGB and masks)
  std::vector<std::string> val;   // the same of validation arms (may be empty)
  std::string out;
  int frame_stride = 3;  // every n-th frame of an episode
  int batch = 16;        // crops per step
  int crop = 128;        // their side
  int64_t steps = 4000;
  double lr = 3e-3;
  double weight_decay = 1e-4;
  double dice_weight = 0.5;
  int val_frames = 240;  // validation frames segmented at each checkpoint, evenly spaced
  uint64_t seed = 1;
  int threads = 2;
  int log_every = 50;
  int checkpoint_every = 250;
  int64_t stop_after = -1;  // stop after this many steps in this invocation (-1: no)
};

absl::Status ValidateSegmenterTrainConfig(const SegmenterTrainConfig& c);

struct SegmenterTrainSummary {
  int64_t step = 0;
  bool complete = false;
  double final_loss = 0;
  double seconds = 0;
  std::map<std::string, double> val_iou;  // task -> mean IoU ("all": every frame); empty: no --val
};

absl::StatusOr<SegmenterTrainSummary> RunSegmenterTraining(const SegmenterTrainConfig& c);

}  // namespace vicx::train
