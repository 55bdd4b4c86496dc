// The translators the closed loop compares, as TranslateFns over plan videos:
//   true  the plan's true states (oracle plans only): the upper bound, a perfect translator;
//   v2t5  V2T-ICON with N = 5 retrieved references (the paper's method);
//   v2t0  V2T-ICON with no references (N = 0);
//   knn   the mean state of the 5 nearest references by cosine of each frame (no model, no
//         context gate: MeanState of RetrieveRefs' references, Translator::KnnStates in process).
// The learned ones run in process (a store and a model loaded here) or on a vicx-server, with
// the same states either way.
// Full-scene plan frames are segmented to arm-only first: with the oracle's render masks, or by
// a colour key on the embodiment's robot colours (for videos from outside).
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/loop/closed_loop.h"
#include "client/rpc/translator_client.h"
#include "core/translator/translator.h"
#include "sim/embodiment.h"

namespace vicx {

enum class TranslatorKind { kTrue, kV2t5, kV2t0, kKnn };

// References the kNN baseline averages.
inline constexpr int kKnnRefs = 5;

absl::StatusOr<TranslatorKind> ParseTranslator(const std::string& name);
const char* TranslatorName(TranslatorKind k);

enum class SegmentMethod { kMask, kColorKey };
absl::StatusOr<SegmentMethod> ParseSegmentMethod(const std::string& name);  // mask | color-key

// Arm-only frames of a plan: as they are, or segmented (errors say why, e.g. no masks).
absl::StatusOr<std::vector<Image>> ArmOnlyFrames(const PlanVideo& plan, SegmentMethod method,
                                                 sim::Embodiment embodiment);

// Exactly one of `local` and `remote` is set; both outlive the returned function.
struct TranslationBackend {
  const Translator* local = nullptr;
  TranslatorClient* remote = nullptr;
  bool raw_frames = false;  // send frames to `remote` raw (loopback) instead of PNG
};

TranslateFn MakeTranslateFn(TranslatorKind kind, TranslationBackend backend, SegmentMethod segment,
                            sim::Embodiment embodiment);

}  // namespace vicx
