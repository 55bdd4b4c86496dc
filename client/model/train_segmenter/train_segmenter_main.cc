// `vicx-train-segmenter --data D[,D...] --out DIR [flags]`: trains the arm segmenter on
// full-scene datasets and writes segmenter.safetensors + segmenter.json (segmenter_trainer.h).
#include <cstdio>
#include <string>

#include "absl/strings/str_split.h"
#include "client/model/train/trainer_cli.h"
#include "client/model/train_segmenter/segmenter_trainer.h"
#include "core/base/flags.h"

namespace vicx::train {
namespace {

int Fail(const absl::Status& st) { return TrainerFail("vicx-train-segmenter", st); }

int Main(int argc, char** argv) {
  SegmenterTrainConfig c;
  std::string data, val;
  int64_t seed = int64_t(c.seed);
  FlagSet f("vicx-train-segmenter",
            "Trains the arm segmenter (core/segmenter/arm_segmenter.h): full-scene frame ->\n"
            "robot mask, on datasets collected with `vicx collect --rgb` (masks on) in canonical\n"
            "and training-range family arms; --val takes validation-range family arms only.\n"
            "Writes segmenter.safetensors + segmenter.json, loss.csv and val.csv into --out;\n"
            "rerunning the same command resumes from its checkpoint, a larger --steps extends a\n"
            "finished run.");
  f.String("data", &data, "comma-separated training dataset directories (required)");
  f.String("val", &val, "comma-separated validation dataset directories");
  f.String("out", &c.out, "output directory (required)");
  f.Int("frame-stride", &c.frame_stride, "keep every n-th frame of each episode");
  f.Int("batch", &c.batch, "augmented crops per optimizer step");
  f.Int("crop", &c.crop, "side of the crops (a multiple of 8)");
  f.Int("steps", &c.steps, "optimizer steps of the whole run");
  f.Double("lr", &c.lr, "peak AdamW learning rate (5% warmup, cosine to 0.05x)");
  f.Double("weight-decay", &c.weight_decay, "AdamW decoupled weight decay");
  f.Double("dice-weight", &c.dice_weight, "weight of the soft Dice term beside the BCE");
  f.Int("val-frames", &c.val_frames, "validation frames segmented at each checkpoint");
  f.Int("seed", &seed, "seed of the initialisation and the batches");
  f.Int("threads", &c.threads, "LibTorch and loading threads");
  f.Int("log-every", &c.log_every, "steps between progress lines");
  f.Int("checkpoint-every", &c.checkpoint_every, "steps between checkpoints (and validations)");
  f.Int("stop-after", &c.stop_after, "stop after this many steps in this invocation (-1: no)");
  if (int rc = TrainerParse("vicx-train-segmenter", f, argc, argv); rc >= 0) return rc;
  if (seed < 0) return Fail(absl::InvalidArgumentError("--seed: must be >= 0"));
  c.seed = uint64_t(seed);
  c.data = absl::StrSplit(data, ',', absl::SkipWhitespace());
  c.val = absl::StrSplit(val, ',', absl::SkipWhitespace());
  auto sum = RunSegmenterTraining(c);
  if (!sum.ok()) return Fail(sum.status());
  return 0;
}

}  // namespace
}  // namespace vicx::train

int main(int argc, char** argv) { return vicx::train::Main(argc - 1, argv + 1); }
