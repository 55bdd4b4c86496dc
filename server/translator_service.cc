#include "server/translator_service.h"

#include <chrono>
#include <cmath>
#include <numeric>
#include <utility>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/base/parallel_runs.h"
#include "core/base/status_macros.h"
#include "server/auth.h"
#include "server/segmenter.h"
#include "server/service_call.h"

namespace vicx::server {
namespace {

namespace pb = vicx::v1;

constexpr int kDefaultRefs = 5;
constexpr int kMaxRetrieveK = 64;

void SetRefs(const ReferenceStore& store, const std::vector<Hit>& hits, pb::FrameRefs* out) {
  for (const Hit& h : hits) {
    pb::Reference* r = out->add_refs();
    const StoreEpisode& e = store.episode(h);
    r->set_episode(e.id);
    r->set_task(e.task);
    r->set_embodiment(e.embodiment);
    r->set_frame_index(store.frame(h));
    r->set_score(h.score);
    SetState(store.state(h), r->mutable_state());
    r->set_ref_id((uint64_t(h.shard) << 32) | h.row);
  }
}

// The query vectors of a RetrieveRefsRequest's embeddings: `dim` values each, finite,
// L2-normalised; at most `max` of them.
absl::StatusOr<std::vector<float>> Embeddings(const pb::RetrieveRefsRequest& req, int dim,
                                              int max) {
  const int n = req.embeddings_size();
  if (n > max) {
    return absl::InvalidArgumentError(absl::StrCat("embeddings: ", n, " queries, at most ", max));
  }
  std::vector<float> q;
  q.reserve(size_t(n) * dim);
  for (int i = 0; i < n; ++i) {
    const auto& v = req.embeddings(i).values();
    if (v.size() != dim) {
      return absl::InvalidArgumentError(absl::StrCat("embeddings[", i, "].values: ", v.size(),
                                                     " values, the store's features have ", dim));
    }
    double norm = 0;
    for (float x : v) {
      if (!std::isfinite(x)) {
        return absl::InvalidArgumentError(absl::StrCat("embeddings[", i, "].values: not finite"));
      }
      norm += double(x) * x;
    }
    if (std::abs(std::sqrt(norm) - 1.0) > 1e-3) {
      return absl::InvalidArgumentError(absl::StrCat("embeddings[", i, "].values: norm ",
                                                     std::sqrt(norm), ", must be L2-normalised"));
    }
    q.insert(q.end(), v.begin(), v.end());
  }
  return q;
}

// The translator's stage times, and the total of all stages, into the response's.
void SetTimings(const TranslateTimings& t, pb::StageTimings* tm) {
  tm->set_encode_ms(t.encode_ms);
  tm->set_retrieve_ms(t.retrieve_ms);
  tm->set_queue_ms(t.queue_ms);
  tm->set_model_ms(t.model_ms);
  tm->set_total_ms(tm->decode_ms() + tm->segment_ms() + t.encode_ms + t.retrieve_ms + t.queue_ms +
                   t.model_ms);
}

}  // namespace

absl::StatusOr<TranslateOptions> TranslatorService::ParseOptions(const pb::TranslateOptions& o,
                                                                 const ServingBundle& b) const {
  switch (o.input_kind()) {
    case pb::INPUT_KIND_UNSPECIFIED:
    case pb::INPUT_KIND_ARM_ONLY:
      break;
    case pb::INPUT_KIND_FULL_SCENE:  // Segmenter::FromOptions checks its segmentation
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("options.input_kind: unknown value ", int(o.input_kind())));
  }
  TranslateOptions t;
  const int max_refs = b.engine->meta().arch.max_refs;
  if (o.has_num_refs() && o.num_refs() > uint32_t(max_refs)) {
    return absl::InvalidArgumentError(absl::StrCat("options.num_refs: ", o.num_refs(),
                                                   " is outside 0..", max_refs,
                                                   " (the model's context size)"));
  }
  t.num_refs = o.has_num_refs() ? int(o.num_refs()) : std::min(kDefaultRefs, max_refs);
  t.overlap = options_.overlap;
  t.search_threads = options_.search_threads;
  t.encode_threads = options_.encode_threads;
  t.keep_refs = o.return_refs();
  for (int i = 0; i < o.exclude_episodes_size(); ++i) {
    if (o.exclude_episodes(i).empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("options.exclude_episodes[", i, "]: empty episode id"));
    }
  }
  t.filter.exclude_episodes.assign(o.exclude_episodes().begin(), o.exclude_episodes().end());
  t.filter.tasks.assign(o.tasks().begin(), o.tasks().end());
  t.filter.embodiments.assign(o.embodiments().begin(), o.embodiments().end());
  return t;
}

int64_t TranslatorService::KeptBytes(ImageSize size, int frames) const {
  const ImageSize kept = FitWithin(size, options_.frame_side);
  return int64_t(frames) * kept.width * kept.height * 3;
}

int64_t TranslatorService::DecodedBytes(ImageSize size, int frames, bool segmented) const {
  return int64_t(size.width) * size.height * 3 * (segmented ? 2 : 1) + KeptBytes(size, frames);
}

absl::StatusOr<Image> TranslatorService::ArmOnlyFrame(const pb::Frame& frame, int index,
                                                      ImageSize first, const Segmenter& seg,
                                                      bool masks, double* decode_ms,
                                                      double* segment_ms) const {
  auto t0 = std::chrono::steady_clock::now();
  if (masks && !frame.mask().empty()) {
    VICX_ASSIGN_OR_RETURN(Image mask, DecodeMaskOf(frame, index, first, options_.frames.max_side));
    VICX_ASSIGN_OR_RETURN(mask, ShrinkToFit(std::move(mask), options_.frame_side));
    *decode_ms += MsSince(t0);
    return mask;
  }
  VICX_ASSIGN_OR_RETURN(Image img, DecodeFrameOf(frame, index, first, options_.frames.max_side));
  *decode_ms += MsSince(t0);
  if (seg.active()) {
    t0 = std::chrono::steady_clock::now();
    VICX_ASSIGN_OR_RETURN(img, seg.Apply(img, absl::StrCat("frames[", index, "]"), masks));
    *segment_ms += MsSince(t0);
  }
  t0 = std::chrono::steady_clock::now();
  VICX_ASSIGN_OR_RETURN(img, ShrinkToFit(std::move(img), options_.frame_side));
  *decode_ms += MsSince(t0);
  return img;
}

absl::StatusOr<std::vector<Image>> TranslatorService::ArmOnlyFrames(
    const google::protobuf::RepeatedPtrField<pb::Frame>& wire, const Segmenter& seg, bool masks,
    const Call& call, pb::StageTimings* tm, DecodeBudget::Reservation* held) {
  const FrameLimits& limits = options_.frames;
  VICX_RETURN_IF_ERROR(CheckFrameCount(wire.size(), limits));
  VICX_ASSIGN_OR_RETURN(const ImageSize size, FrameSize(wire[0], limits.max_side, "frames[0]"));
  VICX_ASSIGN_OR_RETURN(*held, decoded_.Reserve(DecodedBytes(size, wire.size(), seg.active())));
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Image> frames(size_t(wire.size()));
  // Per frame, so that runs on several threads never share a sum.
  std::vector<double> decode_ms(frames.size()), segment_ms(frames.size());
  VICX_RETURN_IF_ERROR(
      ParallelRuns(frames.size(), options_.encode_threads, [&](size_t i) -> absl::Status {
        VICX_ASSIGN_OR_RETURN(frames[i], ArmOnlyFrame(wire[int(i)], int(i), size, seg, masks,
                                                      &decode_ms[i], &segment_ms[i]));
        if (i % 32 == 31) return call.Alive();  // a long request stops at its cap
        return absl::OkStatus();
      }));
  // The stages' shares of the wall time: on several threads their summed times exceed it.
  const double wall = MsSince(t0);
  const double decode = std::accumulate(decode_ms.begin(), decode_ms.end(), 0.0);
  const double segment = std::accumulate(segment_ms.begin(), segment_ms.end(), 0.0);
  const double scale = decode + segment > 0 ? wall / (decode + segment) : 0.0;
  tm->set_decode_ms(decode * scale);
  if (seg.active()) tm->set_segment_ms(segment * scale);
  VICX_RETURN_IF_ERROR(call.Alive());
  return frames;
}

TranslatorService::TranslatorService(ServiceOptions options, WindowBatcher* batcher,
                                     ServerMetrics* metrics, std::function<absl::Status()> reload)
    : options_(std::move(options)),
      decoded_(options_.max_decoded_bytes),
      batcher_(batcher),
      metrics_(metrics),
      reload_(std::move(reload)) {}

void TranslatorService::SetBundle(std::shared_ptr<const ServingBundle> bundle) {
  std::lock_guard<std::mutex> lock(mu_);
  bundle_ = std::move(bundle);
}

std::shared_ptr<const ServingBundle> TranslatorService::bundle() const {
  std::lock_guard<std::mutex> lock(mu_);
  return bundle_;
}

void TranslatorService::RecordStages(const pb::StageTimings& tm, bool segmented) const {
  metrics_->Stage("decode", tm.decode_ms() / 1000);
  if (segmented) metrics_->Stage("segment", tm.segment_ms() / 1000);
  metrics_->Stage("encode", tm.encode_ms() / 1000);
  metrics_->Stage("retrieve", tm.retrieve_ms() / 1000);
  metrics_->Stage("queue", tm.queue_ms() / 1000);
  metrics_->Stage("model", tm.model_ms() / 1000);
  metrics_->Stage("total", tm.total_ms() / 1000);
}

grpc::Status TranslatorService::TranslateVideo(grpc::ServerContext* ctx,
                                               const pb::TranslateVideoRequest* req,
                                               pb::TranslateVideoResponse* resp) {
  Call call(this, ctx, "TranslateVideo");
  auto run = [&]() -> absl::Status {
    VICX_RETURN_IF_ERROR(call.Begin());
    // On its way to the model: a batch being formed now may wait for it.
    BatchRunner runner(batcher_, call, batcher_->Announce());
    const ServingBundle& b = call.bundle();
    VICX_ASSIGN_OR_RETURN(const TranslateOptions opts, ParseOptions(req->options(), b));
    call.Note(req->frames_size(), opts.num_refs);
    VICX_ASSIGN_OR_RETURN(const Segmenter seg,
                          Segmenter::FromOptions(req->options(), limits(), b.segmenter));
    pb::StageTimings* tm = resp->mutable_timings();
    DecodeBudget::Reservation held;
    VICX_ASSIGN_OR_RETURN(
        std::vector<Image> frames,
        ArmOnlyFrames(req->frames(), seg, b.translator->encoder().reads_mask(), call, tm, &held));
    VICX_ASSIGN_OR_RETURN(const Translation tr,
                          b.translator->Translate(std::move(frames), opts, &runner));

    for (const RobotState& s : tr.states) SetState(s, resp->add_states());
    for (const auto& hits : tr.refs) SetRefs(*b.store, hits, resp->add_refs());
    resp->set_model_id(b.model_id);
    resp->set_store_id(b.store_id);
    resp->set_num_refs(uint32_t(opts.num_refs));
    SetTimings(tr.timings, tm);
    RecordStages(*tm, seg.active());
    return absl::OkStatus();
  };
  return call.Finish(run());
}

grpc::Status TranslatorService::RetrieveRefs(grpc::ServerContext* ctx,
                                             const pb::RetrieveRefsRequest* req,
                                             pb::RetrieveRefsResponse* resp) {
  Call call(this, ctx, "RetrieveRefs");
  auto run = [&]() -> absl::Status {
    VICX_RETURN_IF_ERROR(call.Begin());
    const ServingBundle& b = call.bundle();
    if (req->k() > uint32_t(kMaxRetrieveK)) {
      return absl::InvalidArgumentError(
          absl::StrCat("k: ", req->k(), " is outside 1..", kMaxRetrieveK));
    }
    const int k = req->k() == 0 ? kDefaultRefs : int(req->k());
    VICX_ASSIGN_OR_RETURN(TranslateOptions opts, ParseOptions(req->options(), b));
    // The nearest references by cosine, as for embeddings: the context gate's re-ranking is part
    // of translating, not of retrieval (and the kNN baseline is the nearest references' mean).
    opts.context_gate = false;
    const bool have_frames = req->frames_size() > 0, have_emb = req->embeddings_size() > 0;
    if (have_frames == have_emb) {
      return absl::InvalidArgumentError("frames/embeddings: send exactly one of the two");
    }
    pb::StageTimings* tm = resp->mutable_timings();
    std::vector<std::vector<Hit>> hits;
    if (have_frames) {
      call.Note(req->frames_size(), k);
      VICX_ASSIGN_OR_RETURN(const Segmenter seg,
                            Segmenter::FromOptions(req->options(), limits(), b.segmenter));
      DecodeBudget::Reservation held;
      VICX_ASSIGN_OR_RETURN(
          std::vector<Image> frames,
          ArmOnlyFrames(req->frames(), seg, b.translator->encoder().reads_mask(), call, tm, &held));
      VICX_ASSIGN_OR_RETURN(const EncodedVideo video,
                            b.translator->Encode(std::move(frames), 0, opts.encode_threads));
      tm->set_encode_ms(video.encode_ms);
      VICX_RETURN_IF_ERROR(call.Alive());
      const auto t0 = std::chrono::steady_clock::now();
      VICX_ASSIGN_OR_RETURN(hits, b.translator->Retrieve(video.features, k, opts));
      tm->set_retrieve_ms(MsSince(t0));
    } else {
      call.Note(req->embeddings_size(), k);
      const auto t0 = std::chrono::steady_clock::now();
      VICX_ASSIGN_OR_RETURN(const std::vector<float> q,
                            Embeddings(*req, b.store->dim(), options_.frames.max_frames));
      VICX_RETURN_IF_ERROR(b.store->Search(q.data(), req->embeddings_size(), k, opts.filter, &hits,
                                           opts.search_threads));
      tm->set_retrieve_ms(MsSince(t0));
    }
    for (const auto& h : hits) SetRefs(*b.store, h, resp->add_results());
    tm->set_total_ms(tm->decode_ms() + tm->segment_ms() + tm->encode_ms() + tm->retrieve_ms());
    return absl::OkStatus();
  };
  return call.Finish(run());
}

grpc::Status TranslatorService::GetInfo(grpc::ServerContext* ctx, const pb::GetInfoRequest*,
                                        pb::GetInfoResponse* resp) {
  Call call(this, ctx, "GetInfo");
  auto run = [&]() -> absl::Status {
    if (absl::Status st = call.Begin(); !st.ok()) return st;
    const ServingBundle& b = call.bundle();
    const v2t::ModelMeta& m = b.engine->meta();
    pb::ModelInfo* mi = resp->mutable_model();
    mi->set_model_id(b.model_id);
    mi->set_encoder_id(m.encoder_id);
    mi->set_hidden(uint32_t(m.arch.hidden));
    mi->set_heads(uint32_t(m.arch.heads));
    mi->set_ref_layers(uint32_t(m.arch.ref_layers));
    mi->set_temp_layers(uint32_t(m.arch.temp_layers));
    mi->set_rounds(uint32_t(m.arch.rounds));
    mi->set_window(uint32_t(m.arch.window));
    mi->set_max_refs(uint32_t(m.arch.max_refs));
    mi->set_image_dim(uint32_t(m.arch.image_dim));
    mi->set_git_revision(m.git_revision);
    mi->set_training_json(m.training_json);
    pb::StoreInfo* si = resp->mutable_store();
    si->set_store_id(b.store_id);
    si->set_encoder_id(b.store->encoder_id());
    si->set_entries(uint64_t(b.store->size()));
    for (int s = 0; s < b.store->num_shards(); ++s) {
      si->add_shard_entries(uint64_t(b.store->shard_size(s)));
    }
    si->set_episodes(uint32_t(b.store->episodes().size()));
    si->set_dim(uint32_t(b.store->dim()));
    si->set_dtype(b.store->dtype() == FeatureDtype::kF16 ? "f16" : "f32");
    resp->set_server_version(VICX_VERSION);
    resp->set_max_frames(uint32_t(options_.frames.max_frames));
    resp->set_max_batch_windows(uint32_t(batcher_->options().max_batch_windows));
    resp->set_loaded_unix_ms(uint64_t(b.loaded_unix_ms));
    if (b.segmenter != nullptr) {
      pb::SegmenterInfo* gi = resp->mutable_segmenter();
      gi->set_segmenter_id(b.segmenter->sha256());
      gi->set_dir(b.segmenter_dir);
      gi->set_training_json(b.segmenter_json);
      gi->set_logit_threshold(b.segmenter->logit_threshold());
    }
    return absl::OkStatus();
  };
  return call.Finish(run());
}

grpc::Status TranslatorService::Reload(grpc::ServerContext* ctx, const pb::ReloadRequest*,
                                       pb::ReloadResponse* resp) {
  Call call(this, ctx, "Reload");
  auto run = [&]() -> absl::Status {
    if (absl::Status st = call.Begin(); !st.ok()) return st;
    if (absl::Status st = reload_(); !st.ok()) return st;
    auto b = bundle();
    resp->set_model_id(b->model_id);
    resp->set_store_id(b->store_id);
    return absl::OkStatus();
  };
  return call.Finish(run());
}

}  // namespace vicx::server
