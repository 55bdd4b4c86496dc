// Video -> robot-state trajectory: the frozen encoder, reference retrieval and V2T-ICON together.
//
// This is the whole translation path the server's TranslateVideo runs and the offline
// evaluation measures: every arm-only frame is encoded, its top-N references are retrieved
// from the store (cosine on global features, the request's filter applied; the context gate
// re-ranks those of the frames it does not trust), the video is cut into model windows, each
// window runs through the engine with its frames' references, and the window outputs are
// blended, denormalised and moved toward the references by the context gate, and each gripper
// opening is read by the gripper head from the frame around the translated hand (both from the
// model's calibration, core/calibration/). One call does all of it: Translate for a whole
// video, StreamTranslation for one that arrives a few frames at a time. Where the windows run is
// the caller's (WindowRunner): the engine in process, the server's batcher across requests.
//
// The kNN baseline, the mean state of each frame's nearest references by cosine, is KnnStates
// of Retrieve without the gate: the same definition in process and through RetrieveRefs.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/calibration/calibration.h"
#include "core/data/store.h"
#include "core/encoders/encoder.h"
#include "core/v2t/engine.h"

namespace vicx {

struct TranslateOptions {
  int num_refs = 5;        // references per frame; 0 runs the model without context
  int overlap = 5;         // frames shared by consecutive windows
  SearchFilter filter;     // e.g. leave-one-episode-out
  int search_threads = 1;  // a server runs many requests at once: one thread each by default
  int encode_threads = 1;  // frames encoded at once (a request at a time: up to the cores)
  bool keep_refs = false;  // return the retrieved references per frame
  // Apply the calibration's fallbacks to the references, where it has them: the context gate
  // (per frame) and the window agreement check (per model window).
  bool context_gate = true;
};

// Milliseconds per stage of one translation.
struct TranslateTimings {
  double encode_ms = 0, retrieve_ms = 0, queue_ms = 0, model_ms = 0;
};

struct Translation {
  std::vector<RobotState> states;      // one per frame
  std::vector<std::vector<Hit>> refs;  // per frame, when keep_refs (N = 0: max_refs of them)
  // Per model window (N > 0): the median distance (m) between the network's hand and its
  // references' mean over the window's frames, what the window agreement check reads.
  std::vector<double> window_median_m;
  TranslateTimings timings;
};

// Where a translation's model windows run, and whether it may go on.
class WindowRunner {
 public:
  virtual ~WindowRunner() = default;
  // Runs `windows` on the translator's engine: (*outputs)[i] is windows[i]'s output, as
  // v2t::Engine::Forward gives it. Adds the time they queued and ran to `timings`.
  virtual absl::Status Run(std::vector<v2t::Window> windows,
                           std::vector<std::vector<float>>* outputs, TranslateTimings* timings) = 0;
  // Asked between stages: an error (the deadline passed, the caller went away) ends the
  // translation with it.
  virtual absl::Status Alive() const { return absl::OkStatus(); }
};

// In process: one engine call per Run.
class EngineRunner final : public WindowRunner {
 public:
  explicit EngineRunner(const v2t::Engine& engine) : engine_(engine) {}
  absl::Status Run(std::vector<v2t::Window> windows, std::vector<std::vector<float>>* outputs,
                   TranslateTimings* timings) override;

 private:
  const v2t::Engine& engine_;
};

// A video as the translator reads it: the encoder's features of every frame (with the arm mask
// the re-ranking reads, where it reads them), and the arm-only frames, which the gripper head
// reads (kept only when the calibration has one; a video without them keeps the network's
// openings).
struct EncodedVideo {
  std::vector<ImageFeatures> features;
  std::vector<Image> arm_frames;
  double encode_ms = 0;
};

class StreamTranslation;

class Translator {
 public:
  // The store and engine must outlive the translator. Fails unless the model was trained on the
  // store's encoder and image layout, and the calibration fits both (CheckCalibrationStore).
  static absl::StatusOr<std::unique_ptr<Translator>> Create(const ReferenceStore* store,
                                                            const v2t::Engine* engine,
                                                            calib::Calibration calibration = {},
                                                            SearchFn search = nullptr);

  // Arm-only frames (RGB, robot on black, any length >= 1) -> one state per frame. Windows run
  // on `runner` (null: the engine, in this thread).
  absl::StatusOr<Translation> Translate(std::vector<Image> arm_frames,
                                        const TranslateOptions& options,
                                        WindowRunner* runner = nullptr) const;
  // The same from a video encoded once (to translate it several ways).
  absl::StatusOr<Translation> Translate(const EncodedVideo& video, const TranslateOptions& options,
                                        WindowRunner* runner = nullptr) const;
  // Frames [first, first + n) of a video arrive here in order; see StreamTranslation.
  absl::StatusOr<std::unique_ptr<StreamTranslation>> StartStream(const TranslateOptions& options,
                                                                 WindowRunner* runner) const;

  // Encodes arm-only frames, 1..4096 of them (errors name the frame: "frames[first + i]: ...";
  // the first failing frame's, however many threads). `threads` split the frames in runs; the
  // features do not depend on it.
  absl::StatusOr<EncodedVideo> Encode(std::vector<Image> arm_frames, int first = 0,
                                      int threads = 1) const;
  // The k references of each frame (k = 0: none), features checked against the store's layout,
  // with the options' filter and search threads: the k nearest by cosine, except for the frames
  // the calibration's context gate re-ranks (not when `options.context_gate` is false).
  absl::StatusOr<std::vector<std::vector<Hit>>> Retrieve(const std::vector<ImageFeatures>& frames,
                                                         int k,
                                                         const TranslateOptions& options) const;
  // The kNN baseline's prediction per frame: the mean state of its `hits` (zeros for none).
  std::vector<RobotState> KnnStates(const std::vector<std::vector<Hit>>& hits) const;

  const ImageEncoder& encoder() const { return *encoder_; }
  // Whether Encode adds arm masks: the gate re-ranks on them and the store keeps them.
  bool uses_masks() const;
  const v2t::Engine& engine() const { return *engine_; }
  const ReferenceStore& store() const { return *store_; }
  const calib::Calibration& calibration() const { return calibration_; }
  // ModelId of the weights and the calibration.
  const std::string& model_id() const { return model_id_; }

 private:
  friend class StreamTranslation;
  Translator() = default;
  absl::Status CheckOptions(const TranslateOptions& options) const;
  v2t::Window MakeWindow(const std::vector<ImageFeatures>& frames,
                         const std::vector<std::vector<Hit>>& hits, int start, int length,
                         int num_refs) const;
  // Frame `row`'s state: blended normalised output row `row` of `blended`, denormalised, and moved
  // toward the mean state of `refs` (those the model read) as far as the context gate says.
  RobotState OutputState(const std::vector<float>& blended, int row,
                         absl::Span<const Hit> refs) const;
  // The calibration's window agreement check on the model's outputs for `spans` (normalised
  // [length x 4] each), when `apply`: a window whose answers are too far from the first
  // `num_refs` references of its frames gets their mean states instead. Each window's median
  // distance goes to `medians` (may be null).
  void CheckWindowAgreement(const std::vector<std::pair<int, int>>& spans,
                            const std::vector<std::vector<Hit>>& hits, int num_refs, bool apply,
                            std::vector<std::vector<float>>* outputs,
                            std::vector<double>* medians) const;
  // Writes into state[3] the opening the gripper head reads in `arm_frame` at the state's xyz;
  // unchanged without a head, or where it finds no hand there.
  void ApplyGripperHead(const Image& arm_frame, RobotState* state) const;

  const ReferenceStore* store_ = nullptr;
  const v2t::Engine* engine_ = nullptr;
  calib::Calibration calibration_;
  std::string model_id_;
  std::unique_ptr<ImageEncoder> encoder_;
  SearchFn search_;
};

// A translation fed a few frames at a time (TranslateStream): each window runs as soon as the
// frames after it have arrived, and a frame's state is final once every window that covers it
// has run. Its states equal Translate's for the whole video. Not thread-safe.
class StreamTranslation {
 public:
  StreamTranslation(const StreamTranslation&) = delete;  // its runner may be its own member
  StreamTranslation& operator=(const StreamTranslation&) = delete;
  // Appends frames; returns the states that became final, those of frames emitted() before the
  // call onwards.
  absl::StatusOr<std::vector<RobotState>> Push(std::vector<Image> arm_frames);
  // No more frames: runs the remaining windows and returns the remaining states.
  absl::StatusOr<std::vector<RobotState>> Close();
  int frames() const { return int(features_.size()); }
  int emitted() const { return emitted_; }

 private:
  friend class Translator;
  StreamTranslation(const Translator& t, const TranslateOptions& o, WindowRunner* runner)
      : t_(t), o_(o), local_(t.engine()), runner_(runner ? runner : &local_) {}
  absl::Status RunWindows(std::vector<std::pair<int, int>> spans);
  std::vector<RobotState> Emit(int upto);

  const Translator& t_;
  const TranslateOptions o_;
  EngineRunner local_;
  WindowRunner* const runner_;
  std::vector<ImageFeatures> features_;
  std::vector<std::vector<Hit>> hits_;
  std::vector<Image> arm_frames_;           // not yet emitted (the gripper head reads them)
  std::vector<std::pair<int, int>> spans_;  // windows run so far
  std::vector<std::vector<float>> outputs_;
  int emitted_ = 0;
  bool closed_ = false;
};

// The mean of `states` (zeros for none), summed then divided: the kNN baseline's prediction from
// a frame's reference states, wherever they come from (the store, or RetrieveRefs on the wire).
RobotState MeanState(absl::Span<const RobotState> states);

// A translator together with the store and engine it reads, as the offline tools open them.
struct LoadedTranslator {
  std::unique_ptr<ReferenceStore> store;
  std::unique_ptr<v2t::Engine> engine;
  std::unique_ptr<Translator> translator;
};
// Opens the store (every shard's checksum verified), the model for the store's encoder with its
// calibration, and the translator over them, searching the store exactly.
absl::StatusOr<LoadedTranslator> LoadTranslator(const std::string& model_dir,
                                                const std::string& store_dir);

// Tasks in the model's training summary ("training.tasks" of model.json) of which `store` holds
// no episode (empty when the model does not say). Translator::Create warns about them.
std::vector<std::string> TrainingTasksMissingFromStore(const ReferenceStore& store,
                                                       const v2t::ModelMeta& meta);

// The references the model reads of a frame's `hits`: the first `num_refs` (none for N = 0,
// even when more were retrieved for the caller).
absl::Span<const Hit> ModelRefs(const std::vector<Hit>& hits, int num_refs);

// The model image vector of an encoded frame: patches, then the global feature.
std::vector<float> ImageVector(const ImageFeatures& f);

}  // namespace vicx
