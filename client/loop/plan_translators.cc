#include "client/loop/plan_translators.h"

#include <cstdio>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/image/segment.h"
#include "proto/frame_codec.h"

namespace vicx {
namespace {

namespace pb = vicx::v1;

// The kNN baseline through the server: its RetrieveRefs gives each frame's nearest references.
absl::StatusOr<std::vector<RobotState>> RemoteKnn(TranslatorClient& client,
                                                  const std::vector<Image>& frames,
                                                  const std::vector<Image>* masks,
                                                  pb::ImageEncoding encoding,
                                                  const pb::TranslateOptions& options) {
  pb::RetrieveRefsRequest req;
  req.set_k(kKnnRefs);
  *req.mutable_options() = options;
  req.mutable_options()->clear_num_refs();
  VICX_RETURN_IF_ERROR(EncodeFrames(frames, encoding, req.mutable_frames(), masks));
  VICX_ASSIGN_OR_RETURN(pb::RetrieveRefsResponse resp, client.RetrieveRefs(req));
  if (resp.results_size() != int(frames.size())) {
    return absl::InternalError("RetrieveRefs: one result per frame expected");
  }
  std::vector<RobotState> out;
  std::vector<RobotState> states;
  for (const pb::FrameRefs& fr : resp.results()) {
    if (fr.refs_size() == 0) return absl::InternalError("RetrieveRefs: a frame got no references");
    states.clear();
    for (const pb::Reference& r : fr.refs()) {
      states.push_back({r.state().x(), r.state().y(), r.state().z(), r.state().gripper()});
    }
    out.push_back(MeanState(states));
  }
  return out;
}

// The kNN baseline in process: the same nearest references, from the translator's store.
absl::StatusOr<std::vector<RobotState>> LocalKnn(const Translator& tr, std::vector<Image> frames) {
  VICX_ASSIGN_OR_RETURN(const EncodedVideo video, tr.Encode(std::move(frames)));
  TranslateOptions nearest;
  nearest.context_gate = false;  // as RetrieveRefs: the nearest by cosine, not re-ranked
  VICX_ASSIGN_OR_RETURN(const std::vector<std::vector<Hit>> hits,
                        tr.Retrieve(video.features, kKnnRefs, nearest));
  for (const std::vector<Hit>& fh : hits) {
    if (fh.empty()) return absl::InternalError("the store gave a frame no references");
  }
  return tr.KnnStates(hits);
}

}  // namespace

ColorKeySegmentation RobotColorKey(sim::Embodiment e) {
  const sim::SceneStyle st = sim::StyleFor(e);
  ColorKeySegmentation key;
  for (const std::string* rgba : {&st.arm_rgba, &st.joint_rgba, &st.gripper_rgba}) {
    float r = 0, g = 0, b = 0, a = 0;
    if (std::sscanf(rgba->c_str(), "%f %f %f %f", &r, &g, &b, &a) >= 3) {
      key.colors.push_back(
          {uint8_t(r * 255 + 0.5f), uint8_t(g * 255 + 0.5f), uint8_t(b * 255 + 0.5f)});
    }
  }
  return key;
}

absl::StatusOr<TranslatorKind> ParseTranslator(const std::string& name) {
  if (name == "true") return TranslatorKind::kTrue;
  if (name == "v2t5") return TranslatorKind::kV2t5;
  if (name == "v2t0") return TranslatorKind::kV2t0;
  if (name == "knn") return TranslatorKind::kKnn;
  return absl::InvalidArgumentError(absl::StrCat("--translators: unknown translator '", name,
                                                 "' (known: true, v2t5, v2t0, knn)"));
}

const char* TranslatorName(TranslatorKind k) {
  switch (k) {
    case TranslatorKind::kTrue:
      return "true";
    case TranslatorKind::kV2t5:
      return "v2t5";
    case TranslatorKind::kV2t0:
      return "v2t0";
    case TranslatorKind::kKnn:
      return "knn";
  }
  return "?";
}

absl::StatusOr<SegmentMethod> ParseSegmentMethod(const std::string& name) {
  if (name == "learned") return SegmentMethod::kLearned;
  if (name == "mask") return SegmentMethod::kMask;
  if (name == "color-key") return SegmentMethod::kColorKey;
  return absl::InvalidArgumentError(
      absl::StrCat("--segment: unknown method '", name, "' (known: learned, mask, color-key)"));
}

const char* SegmentMethodName(SegmentMethod m) {
  switch (m) {
    case SegmentMethod::kLearned:
      return "learned";
    case SegmentMethod::kMask:
      return "mask";
    case SegmentMethod::kColorKey:
      return "color-key";
  }
  return "?";
}

absl::StatusOr<std::vector<Image>> ArmOnlyFrames(const PlanVideo& plan, SegmentMethod method,
                                                 sim::Embodiment embodiment,
                                                 const ArmSegmenter* learned,
                                                 std::vector<Image>* masks) {
  if (masks != nullptr) masks->clear();
  if (plan.arm_only) {
    if (masks != nullptr && plan.masks.size() == plan.frames.size()) *masks = plan.masks;
    return plan.frames;
  }
  std::vector<Image> out;
  out.reserve(plan.frames.size());
  if (method == SegmentMethod::kLearned) {
    if (learned == nullptr) return absl::InternalError("segment: no learned segmenter loaded");
    for (size_t i = 0; i < plan.frames.size(); ++i) {
      auto m = learned->Mask(plan.frames[i]);
      if (!m.ok())
        return absl::InvalidArgumentError(
            absl::StrCat("plan frame ", i, ": ", m.status().message()));
      VICX_ASSIGN_OR_RETURN(Image a, ArmOnlyUnderMask(plan.frames[i], *m));
      out.push_back(std::move(a));
      if (masks != nullptr) masks->push_back(*std::move(m));
    }
    return out;
  }
  if (method == SegmentMethod::kMask) {
    if (plan.masks.size() != plan.frames.size()) {
      return absl::FailedPreconditionError(
          "segment: the plan is full-scene and carries no render masks; use --segment color-key");
    }
    for (size_t i = 0; i < plan.frames.size(); ++i) {
      const Image& f = plan.frames[i];
      const Image& m = plan.masks[i];
      if (m.width != f.width || m.height != f.height || m.channels != 1 || f.channels != 3) {
        return absl::InvalidArgumentError(absl::StrCat("plan frame ", i, ": mask does not fit"));
      }
      VICX_ASSIGN_OR_RETURN(Image a, ArmOnlyUnderMask(f, m));
      out.push_back(std::move(a));
    }
    if (masks != nullptr) *masks = plan.masks;
    return out;
  }
  const ColorKeySegmentation key = RobotColorKey(embodiment);
  for (size_t i = 0; i < plan.frames.size(); ++i) {
    auto a = SegmentByColorKey(plan.frames[i], key);
    if (!a.ok())
      return absl::InvalidArgumentError(absl::StrCat("plan frame ", i, ": ", a.status().message()));
    out.push_back(std::move(*a));
  }
  return out;
}

TranslateFn MakeTranslateFn(TranslatorKind kind, TranslationBackend b, SegmentMethod segment,
                            sim::Embodiment embodiment) {
  return [=](const PlanVideo& plan) -> absl::StatusOr<std::vector<RobotState>> {
    if (kind == TranslatorKind::kTrue) {
      if (plan.true_states.size() != plan.frames.size()) {
        return absl::FailedPreconditionError(
            "translator 'true': the planner gave no true states (only the oracle has them)");
      }
      return plan.true_states;
    }
    const int n = kind == TranslatorKind::kV2t0 ? 0 : 5;
    const pb::ImageEncoding enc =
        b.raw_frames ? pb::IMAGE_ENCODING_RAW_RGB8 : pb::IMAGE_ENCODING_PNG;
    pb::TranslateOptions to;
    to.set_num_refs(uint32_t(n));
    if (b.remote != nullptr && segment == SegmentMethod::kLearned && !plan.arm_only) {
      // What a video model sends: the full scene, cut out by the server's learned segmenter.
      to.set_input_kind(pb::INPUT_KIND_FULL_SCENE);
      to.mutable_segmentation()->set_method(pb::Segmentation::METHOD_LEARNED);
      if (kind == TranslatorKind::kKnn) return RemoteKnn(*b.remote, plan.frames, nullptr, enc, to);
      return b.remote->Translate(plan.frames, to, enc, nullptr);
    }
    // The masks the frames were cut with (or that came with arm-only frames) travel with
    // them, for models that read masks; a colour key's are not kept.
    std::vector<Image> masks;
    VICX_ASSIGN_OR_RETURN(std::vector<Image> frames,
                          ArmOnlyFrames(plan, segment, embodiment, b.segmenter, &masks));
    const bool masked = segment != SegmentMethod::kColorKey && masks.size() == frames.size();
    if (b.local != nullptr) {
      if (masked && b.local->encoder().reads_mask()) frames = std::move(masks);
      if (kind == TranslatorKind::kKnn) return LocalKnn(*b.local, std::move(frames));
      TranslateOptions local;
      local.num_refs = n;
      VICX_ASSIGN_OR_RETURN(Translation t, b.local->Translate(std::move(frames), local));
      return t.states;
    }
    if (b.remote == nullptr) return absl::InternalError("no translation backend");
    const std::vector<Image>* sent = masked ? &masks : nullptr;
    if (kind == TranslatorKind::kKnn) return RemoteKnn(*b.remote, frames, sent, enc, to);
    return b.remote->Translate(frames, to, enc, sent);
  };
}

}  // namespace vicx
