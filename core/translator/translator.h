// Video -> robot-state trajectory: the frozen encoder, reference retrieval and V2T-ICON together.
//
// This is the whole translation path the server's TranslateVideo runs and the offline
// evaluation measures: every arm-only frame is encoded, its top-N references are retrieved
// from the store (cosine on global features, the request's filter applied), the video is cut
// into model windows, each window runs through the engine with its frames' references, and the
// window outputs are blended and denormalised into one state per frame (and, for a model with a
// gripper head, each opening is then read from the frame around the translated hand). The kNN
// baseline (the mean state of the retrieved references) comes out of the same retrieval.
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/encoders/encoder.h"
#include "core/data/store.h"
#include "core/v2t/engine.h"

namespace vicx {

struct TranslateOptions {
  int num_refs = 5;          // references per frame; 0 runs the model without context
  int overlap = 5;           // frames shared by consecutive windows
  SearchFilter filter;       // e.g. leave-one-episode-out
  int search_threads = 1;    // a server runs many requests at once: one thread each by default
  bool keep_refs = false;    // return the retrieved references per frame
  bool context_gate = true;  // apply the model's context gate, if it has one (v2t::ContextGate)
};

struct TranslateTimings {
  double encode_ms = 0, retrieve_ms = 0, model_ms = 0;
};

// A video cut into model windows with its references filled in: what Prepare hands to the
// engine (possibly batched with other videos' windows) and Finish turns into states.
struct PreparedVideo {
  int num_frames = 0;
  std::vector<std::pair<int, int>> spans;  // (start, length) per window, as WindowSpans gives
  std::vector<v2t::Window> windows;
  std::vector<std::vector<Hit>> hits;  // per frame
  int num_refs = 0;                    // of each frame's hits, how many the model reads
  bool context_gate = true;            // TranslateOptions::context_gate
  TranslateTimings timings;            // retrieve_ms (and what the caller adds)
};

struct Translation {
  std::vector<RobotState> states;      // one per frame, V2T-ICON
  std::vector<RobotState> knn_states;  // one per frame: mean of the retrieved references
  std::vector<std::vector<Hit>> refs;  // per frame, when keep_refs
  TranslateTimings timings;
};

// Tasks in the model's training summary ("training.tasks" of model.json) of which `store` holds
// no episode (empty when the model does not say). Translator::Create warns about them.
std::vector<std::string> TrainingTasksMissingFromStore(const ReferenceStore& store,
                                                       const v2t::ModelMeta& meta);

class Translator {
 public:
  // Both must outlive the translator. Fails unless the model was trained on the store's encoder
  // and its image vectors have the store's layout.
  static absl::StatusOr<std::unique_ptr<Translator>> Create(const ReferenceStore* store,
                                                            const v2t::Engine* engine,
                                                            SearchFn search = nullptr);

  const ImageEncoder& encoder() const { return *encoder_; }
  // Whether Encode adds arm masks to the frames: the model's gate re-ranks on them and the store
  // keeps them (v2t::ContextGate::rerank_mask_grow).
  bool uses_masks() const;

  // From arm-only frames (RGB, robot on black), any length >= 1.
  absl::StatusOr<Translation> Translate(const std::vector<Image>& arm_frames,
                                        const TranslateOptions& options) const;
  // From frames already encoded with encoder().
  absl::StatusOr<Translation> TranslateFeatures(const std::vector<ImageFeatures>& frames,
                                                const TranslateOptions& options) const;

  // The stages of TranslateFeatures, for callers that run the engine themselves (the server
  // batches windows of concurrent requests): Encode, Prepare (checks, retrieval, windows),
  // engine().Forward(prepared.windows), Finish.
  absl::StatusOr<std::vector<ImageFeatures>> Encode(const std::vector<Image>& arm_frames) const;
  absl::StatusOr<PreparedVideo> Prepare(const std::vector<ImageFeatures>& frames,
                                        const TranslateOptions& options) const;
  // `outputs[i]` is the engine's output for prepared.windows[i].
  Translation Finish(PreparedVideo prepared, const std::vector<std::vector<float>>& outputs,
                     bool keep_refs) const;

  // Pieces of Prepare for streaming callers, which see a video a few frames at a time.
  // Checks the options against the model (num_refs, overlap).
  absl::Status CheckOptions(const TranslateOptions& options) const;
  // The k references of each frame (k = 0: none), frames checked against the store's layout,
  // with the options' filter and search threads: the k nearest by cosine, except where the
  // model's context gate re-ranks (v2t::ContextGate::rerank_candidates; not when
  // `options.context_gate` is false).
  absl::Status Retrieve(const std::vector<ImageFeatures>& frames, int k,
                        const TranslateOptions& options, std::vector<std::vector<Hit>>* hits) const;
  // The window of frames [start, start + length) with `num_refs` references per frame.
  v2t::Window MakeWindow(const std::vector<ImageFeatures>& frames,
                         const std::vector<std::vector<Hit>>& hits, int start, int length,
                         int num_refs) const;
  // The state of frame `row`: blended normalised output row `row` of `blended`, denormalised,
  // and moved toward the mean state of `refs` (the references the model read for that frame;
  // empty for N = 0) as far as the model's context gate says for their similarity (see
  // v2t::ContextGate; unchanged without a gate).
  RobotState OutputState(const std::vector<float>& blended, int row,
                         absl::Span<const Hit> refs) const;
  // Writes into state[3] the opening the model's gripper head reads in `arm_frame` (the frame
  // `state` was translated from) for a hand at the state's xyz; unchanged without a head, or
  // where the head finds no hand near that point. Translate does it for every frame; callers
  // of the other stages (which see features, not frames) call it per frame.
  void ApplyGripperHead(const Image& arm_frame, RobotState* state) const;
  // The same for a whole video: `states[i]` was translated from `arm_frames[i]`.
  void ApplyGripperHead(const std::vector<Image>& arm_frames,
                        std::vector<RobotState>* states) const;
  bool has_gripper_head() const { return engine_->meta().gripper.enabled; }
  // The mean state of `hits` (the kNN baseline's prediction); zeros for no hits.
  RobotState MeanState(absl::Span<const Hit> hits) const;

  const v2t::Engine& engine() const { return *engine_; }
  const ReferenceStore& store() const { return *store_; }

 private:
  Translator() = default;
  const ReferenceStore* store_ = nullptr;
  const v2t::Engine* engine_ = nullptr;
  std::unique_ptr<ImageEncoder> encoder_;
  SearchFn search_;
};

// A translator together with the store and engine it reads, as the offline tools open them.
struct LoadedTranslator {
  std::unique_ptr<ReferenceStore> store;
  std::unique_ptr<v2t::Engine> engine;
  std::unique_ptr<Translator> translator;
};
// Opens the store (every shard's checksum verified), the model for the store's encoder, and the
// translator over both.
absl::StatusOr<LoadedTranslator> LoadTranslator(const std::string& model_dir,
                                                const std::string& store_dir);

// The mean cosine similarity of a frame's references to it (what the context gate reads); 0 for
// none.
double MeanSimilarity(absl::Span<const Hit> refs);

// How well two patch grids of coverages (values in [0, 1]; negatives count as 0) overlap:
// sum(min(a, b)) / min(sum(a), sum(b)), 1 when the lesser lies wholly inside the greater, 0 when
// either is empty. What the context gate's re-ranking orders candidates by (less the weighted
// CoverageSpill below) where it does not read arm masks (ArmMaskScorer in core/encoders/arm_mask.h, for
// stores that keep them; v2t::ContextGate::rerank_mask_grow).
double CoverageOverlap(absl::Span<const float> a, absl::Span<const float> b);

// The share of `query`'s coverage that lies outside `ref`'s grown by one cell (each cell the
// largest of its 3 x 3 neighbourhood), in [0, 1]: sum(max(q - grown(r), 0)) / sum(q), 0 when the
// query is empty. Both are silhouette patch grids of grid_h x grid_w patches of 2 x 2 sub-cells
// (patch_dim 4), so the cells are those of a 2 grid_h x 2 grid_w grid; negatives count as 0, and
// grids of another length give 0. The re-ranking subtracts it, weighted, from the overlap
// (v2t::ContextGate::rerank_spill_weight).
double CoverageSpill(absl::Span<const float> query, absl::Span<const float> ref, int grid_h,
                     int grid_w);

// The references the model reads of a frame's `hits`: the first `num_refs` (none for N = 0,
// even when more were retrieved for the caller).
absl::Span<const Hit> ModelRefs(const std::vector<Hit>& hits, int num_refs);

// The model image vector of an encoded frame: patches, then the global feature.
std::vector<float> ImageVector(const ImageFeatures& f);

}  // namespace vicx
