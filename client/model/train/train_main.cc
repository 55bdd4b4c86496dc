// `vicx-train --store S --out DIR [--preset cpu|paper] [flags]`: trains V2T-ICON on a
// reference store and writes model.safetensors + model.json (see client/model/train/trainer.h).
//
// The preset is applied first and every flag overrides one of its fields, so `--help` after
// `--preset paper` lists the paper preset's values as the defaults.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/model/train/trainer.h"
#include "core/base/flags.h"

namespace vicx::train {
namespace {

int Fail(const absl::Status& st) {
  const std::string msg(st.message());
  // FlagSet's messages already begin with the command name.
  std::fprintf(stderr, "%s%s\n",
               msg.rfind("vicx-train", 0) == 0 ? "" : "vicx-train: ", msg.c_str());
  return st.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

// The preset named on the command line (or in VICX_PRESET), before the other flags are
// registered with its values as defaults.
std::string PresetArg(int argc, char** argv) {
  std::string preset = "cpu";
  if (const char* env = std::getenv("VICX_PRESET")) preset = env;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--preset") == 0 && i + 1 < argc) preset = argv[i + 1];
    if (std::strncmp(argv[i], "--preset=", 9) == 0) preset = argv[i] + 9;
  }
  return preset;
}

int Main(int argc, char** argv) {
  TrainConfig c;
  std::string preset = PresetArg(argc, argv);
  if (absl::Status st = ApplyPreset(preset, &c); !st.ok()) return Fail(st);
  v2t::Architecture& a = c.arch;
  int64_t seed = int64_t(c.seed);  // the config's seed is unsigned; a negative one is refused
  bool quiet = false;
  FlagSet f("vicx-train",
            "Trains V2T-ICON on a reference store (docs/v2t-icon-model.md) and writes\n"
            "model.safetensors + model.json, loss.csv and loss.png into --out.\n"
            "Rerunning the same command on the same --out resumes from its checkpoint;\n"
            "a larger --steps extends a finished run.");
  std::string augment;
  f.String("store", &c.store, "reference store directory (required)");
  f.String("out", &c.out, "output directory (required)");
  f.String("preset", &preset, "paper (the paper's GPU recipe) or cpu; flags override its fields");
  f.Int("hidden", &a.hidden, "hidden width d");
  f.Int("heads", &a.heads, "attention heads (hidden / heads must be even)");
  f.Int("ref-layers", &a.ref_layers, "reference-attention blocks");
  f.Int("temp-layers", &a.temp_layers, "temporal-attention blocks");
  f.Int("rounds", &a.rounds, "refinement rounds K");
  f.Int("mlp-ratio", &a.mlp_ratio, "MLP width as a multiple of hidden");
  f.Int("window", &a.window, "frames per training window T");
  f.Int("max-refs", &a.max_refs, "references per frame N");
  std::string anchor = v2t::DecoderAnchorName(a.decoder_anchor);
  f.String("decoder-anchor", &anchor,
           "none (the decoder gives the state) or ref_mean (it gives the offset from the mean\n"
           "of the frame's reference states)");
  f.Int("batch", &c.batch, "windows per step");
  f.Int("steps", &c.steps, "optimizer steps of the whole run");
  f.Double("lr", &c.lr, "peak learning rate (Muon and AdamW)");
  f.Double("weight-decay", &c.weight_decay, "decoupled weight decay");
  f.Double("warmup-frac", &c.warmup_frac,
           "share of the steps in linear warmup (then cosine to 0.1 lr)");
  f.Double("full-refs-prob", &c.full_refs_prob,
           "chance a window uses all N references (else a count uniform in 0..N-1)");
  f.Double("grad-clip", &c.grad_clip, "global gradient-norm clip");
  f.String("augment-stores", &augment,
           "comma-separated stores of the store's rollouts seen otherwise, used as extra\n"
           "query views: the arm morphed (vicx index build --arm-morph R) or the same\n"
           "rollouts in other arms (vicx collect --embodiment canonical,family:K, then\n"
           "vicx index build --embodiment family:K)");
  f.Double("augment-prob", &c.augment_prob, "chance a window is drawn from an augmented view");
  f.Double("own-refs-prob", &c.own_refs_prob,
           "chance a window drawn from a view takes its references from the view's own\n"
           "other episodes (the query arm's own pool) instead of the store");
  f.Double("shift-prob", &c.shift_prob,
           "chance a window's query and reference images are all shifted alike (camera moved)");
  f.Int("shift-cells", &c.shift_cells, "largest shift, in encoder grid cells");
  f.Int("seed", &seed, "seed of the initialisation and the window sampler");
  f.Int("threads", &c.threads, "LibTorch and search threads");
  f.Int("log-every", &c.log_every, "steps between progress lines");
  f.Int("checkpoint-every", &c.checkpoint_every, "steps between checkpoints");
  f.Int("stop-after", &c.stop_after,
        "stop after this many steps in this invocation, as an interruption would (-1: no)");
  f.Bool("quiet", &quiet, "no progress bar while computing neighbours");
  if (absl::Status st = f.Parse(argc, argv); !st.ok()) return Fail(st);
  if (f.help_requested()) {
    std::fputs(f.Usage().c_str(), stdout);
    return 0;
  }
  c.preset = preset;
  if (anchor == "ref_mean") {
    a.decoder_anchor = v2t::DecoderAnchor::kRefMean;
  } else if (anchor != "none") {
    return Fail(absl::InvalidArgumentError("--decoder-anchor: none or ref_mean"));
  } else {
    a.decoder_anchor = v2t::DecoderAnchor::kNone;
  }
  c.preset = preset;
  c.augment_stores = absl::StrSplit(augment, ',', absl::SkipWhitespace());
  if (seed < 0) return Fail(absl::InvalidArgumentError("--seed: must be >= 0"));
  c.seed = uint64_t(seed);
  c.progress = !quiet;
  if (absl::Status st = ValidateTrainConfig(c); !st.ok()) return Fail(st);
  auto sum = RunTraining(c);
  if (!sum.ok()) return Fail(sum.status());
  return 0;
}

}  // namespace
}  // namespace vicx::train

int main(int argc, char** argv) { return vicx::train::Main(argc - 1, argv + 1); }
