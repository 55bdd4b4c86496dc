// `vicx-train-encoder --data D[,D...] --out DIR [flags]`: trains the pose encoder on datasets
// rendered in several arms and writes encoder.safetensors + encoder.json (encoder_trainer.h).
#include <cstdio>
#include <string>

#include "absl/strings/str_split.h"
#include "client/model/train/trainer_cli.h"
#include "client/model/train_encoder/encoder_trainer.h"
#include "core/base/flags.h"

namespace vicx::train {
namespace {

int Fail(const absl::Status& st) { return TrainerFail("vicx-train-encoder", st); }

int Main(int argc, char** argv) {
  EncoderTrainConfig c;
  std::string data;
  int64_t seed = int64_t(c.seed);
  FlagSet f("vicx-train-encoder",
            "Trains the pose encoder (core/encoders/pose_cnn.h) to redraw any arm's mask as the\n"
            "canonical arm's silhouette, on cross-arm pairs: datasets\n"
            "collected with `vicx collect --embodiment canonical,family:1,...` (masks on).\n"
            "Writes encoder.safetensors + encoder.json and loss.csv into --out; rerunning the\n"
            "same command resumes from its checkpoint, a larger --steps extends a finished run.\n"
            "Only canonical and training-range family arms are accepted.");
  f.String("data", &data, "comma-separated dataset directories (required)");
  f.String("out", &c.out, "output directory (required)");
  f.Int("frame-stride", &c.frame_stride, "keep every n-th frame of each episode");
  f.Int("pairs", &c.pairs, "(rollout, step) pairs per optimizer step, each in two arms");
  f.Int("steps", &c.steps, "optimizer steps of the whole run");
  f.Double("lr", &c.lr, "peak AdamW learning rate (5% warmup, cosine to 0.1x)");
  f.Double("weight-decay", &c.weight_decay, "AdamW decoupled weight decay");
  f.Int("seed", &seed, "seed of the initialisation and the batches");
  f.Int("threads", &c.threads, "LibTorch and loading threads");
  f.Int("log-every", &c.log_every, "steps between progress lines");
  f.Int("checkpoint-every", &c.checkpoint_every, "steps between checkpoints");
  f.Int("stop-after", &c.stop_after, "stop after this many steps in this invocation (-1: no)");
  if (int rc = TrainerParse("vicx-train-encoder", f, argc, argv); rc >= 0) return rc;
  if (seed < 0) return Fail(absl::InvalidArgumentError("--seed: must be >= 0"));
  c.seed = uint64_t(seed);
  c.data = absl::StrSplit(data, ',', absl::SkipWhitespace());
  auto sum = RunEncoderTraining(c);
  if (!sum.ok()) return Fail(sum.status());
  return 0;
}

}  // namespace
}  // namespace vicx::train

int main(int argc, char** argv) { return vicx::train::Main(argc - 1, argv + 1); }
