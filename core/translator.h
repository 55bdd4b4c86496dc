// Video -> robot-state trajectory: the frozen encoder, reference retrieval and V2T-ICON together.
//
// This is the whole translation path the server's TranslateVideo runs and the offline
// evaluation measures: every arm-only frame is encoded, its top-N references are retrieved
// from the store (cosine on global features, the request's filter applied), the video is cut
// into model windows, each window runs through the engine with its frames' references, and the
// window outputs are blended and denormalised into one state per frame. The kNN baseline (the
// mean state of the retrieved references) comes out of the same retrieval.
#pragma once

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/encoder.h"
#include "core/store.h"
#include "core/v2t/engine.h"

namespace vicx {

struct TranslateOptions {
  int num_refs = 5;         // references per frame; 0 runs the model without context
  int overlap = 5;          // frames shared by consecutive windows
  SearchFilter filter;      // e.g. leave-one-episode-out
  int search_threads = 1;   // a server runs many requests at once: one thread each by default
  bool keep_refs = false;   // return the retrieved references per frame
};

struct TranslateTimings {
  double encode_ms = 0, retrieve_ms = 0, model_ms = 0;
};

struct Translation {
  std::vector<RobotState> states;           // one per frame, V2T-ICON
  std::vector<RobotState> knn_states;       // one per frame: mean of the retrieved references
  std::vector<std::vector<Hit>> refs;       // per frame, when keep_refs
  TranslateTimings timings;
};

class Translator {
 public:
  // Both must outlive the translator. Fails unless the model was trained on the store's encoder
  // and its image vectors have the store's layout.
  static absl::StatusOr<std::unique_ptr<Translator>> Create(const ReferenceStore* store,
                                                           const v2t::Engine* engine);

  const ImageEncoder& encoder() const { return *encoder_; }

  // From arm-only frames (RGB, robot on black), any length >= 1.
  absl::StatusOr<Translation> Translate(const std::vector<Image>& arm_frames,
                                        const TranslateOptions& options) const;
  // From frames already encoded with encoder().
  absl::StatusOr<Translation> TranslateFeatures(const std::vector<ImageFeatures>& frames,
                                                const TranslateOptions& options) const;

 private:
  Translator() = default;
  const ReferenceStore* store_ = nullptr;
  const v2t::Engine* engine_ = nullptr;
  std::unique_ptr<ImageEncoder> encoder_;
};

// The model image vector of an encoded frame: patches, then the global feature.
std::vector<float> ImageVector(const ImageFeatures& f);

}  // namespace vicx
