// The translators the closed loop compares, as TranslateFns over plan videos:
//   true  the plan's true states (oracle plans only): the upper bound, a perfect translator;
//   v2t5  V2T-ICON with N = 5 retrieved references (the paper's method);
//   v2t0  V2T-ICON with no references (N = 0);
//   knn   the mean state of the 5 nearest references by cosine of each frame (no model, no
//         context gate: MeanState of RetrieveRefs' references, Translator::KnnStates in process).
// The learned ones run in process (a store and a model loaded here) or on a vicx-server, with
// the same states either way.
// Full-scene plan frames are segmented to arm-only first: by the learned arm segmenter (on the
// server, which gets the full-scene frames as a video model would send them, or here in
// process), with the oracle's render masks (the perfect segmentation, an ablation), or by a
// colour key on the embodiment's robot colours.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/loop/closed_loop.h"
#include "client/rpc/translator_client.h"
#include "core/image/segment.h"
#include "core/segmenter/arm_segmenter.h"
#include "core/translator/translator.h"
#include "sim/embodiment.h"

namespace vicx {

enum class TranslatorKind { kTrue, kV2t5, kV2t0, kKnn };

// References the kNN baseline averages.
inline constexpr int kKnnRefs = 5;

absl::StatusOr<TranslatorKind> ParseTranslator(const std::string& name);
const char* TranslatorName(TranslatorKind k);

// A colour key on `embodiment`'s arm, joint and gripper colours (what the scene style draws).
ColorKeySegmentation RobotColorKey(sim::Embodiment embodiment);

enum class SegmentMethod { kLearned, kMask, kColorKey };
// learned | mask | color-key
absl::StatusOr<SegmentMethod> ParseSegmentMethod(const std::string& name);
const char* SegmentMethodName(SegmentMethod m);

// Arm-only frames of a plan: as they are, or segmented (errors say why, e.g. no masks);
// kLearned needs `learned`. With `masks`, the robot masks they were cut with go there (the
// render masks, or the learned segmenter's), for models that read masks.
absl::StatusOr<std::vector<Image>> ArmOnlyFrames(const PlanVideo& plan, SegmentMethod method,
                                                 sim::Embodiment embodiment,
                                                 const ArmSegmenter* learned = nullptr,
                                                 std::vector<Image>* masks = nullptr);

// Exactly one of `local` and `remote` is set; both outlive the returned function.
struct TranslationBackend {
  const Translator* local = nullptr;
  TranslatorClient* remote = nullptr;
  bool raw_frames = false;  // send frames to `remote` raw (loopback) instead of PNG
  // The learned segmenter that cuts full-scene plans out in process (kLearned with `local`); a
  // remote server segments with its own.
  const ArmSegmenter* segmenter = nullptr;
};

TranslateFn MakeTranslateFn(TranslatorKind kind, TranslationBackend backend, SegmentMethod segment,
                            sim::Embodiment embodiment);

}  // namespace vicx
