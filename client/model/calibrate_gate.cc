#include "client/model/calibrate_gate.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/model/episode_video.h"
#include "core/base/progress.h"
#include "core/base/stats.h"
#include "core/base/status_macros.h"
#include "core/data/dataset.h"
#include "core/translator/translator.h"

namespace vicx {

absl::StatusOr<GateCalibration> CalibrateGate(const CalibrateGateOptions& o) {
  if (o.datasets.empty()) return absl::InvalidArgumentError("--datasets: at least one is needed");
  if (!(o.zero_percentile >= 0 && o.zero_percentile < o.full_percentile &&
        o.full_percentile <= 100)) {
    return absl::InvalidArgumentError(absl::StrCat("--zero-percentile ", o.zero_percentile,
                                                   ", --full-percentile ", o.full_percentile,
                                                   ": need 0 <= zero < full <= 100"));
  }
  if (!(o.full_distance_percentile >= 0 &&
        o.full_distance_percentile < o.zero_distance_percentile &&
        o.zero_distance_percentile <= 100)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--full-distance-percentile ", o.full_distance_percentile, ", --zero-distance-percentile ",
        o.zero_distance_percentile, ": need 0 <= full < zero <= 100"));
  }
  if (o.threads < 1 || o.threads > 64)
    return absl::InvalidArgumentError("--threads: must be within 1..64");
  if (o.rerank_candidates < 0 || o.rerank_candidates > calib::kMaxRerankCandidates) {
    return absl::InvalidArgumentError(
        absl::StrCat("--rerank-candidates: must be within 0..", calib::kMaxRerankCandidates));
  }
  if (!(o.rerank_spill_weight >= 0 && o.rerank_spill_weight <= calib::kMaxRerankSpillWeight)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--rerank-spill-weight: must be within 0..", calib::kMaxRerankSpillWeight));
  }
  if (o.rerank_mask_grow < 0 || o.rerank_mask_grow > calib::kMaxRerankMaskGrow) {
    return absl::InvalidArgumentError(
        absl::StrCat("--rerank-mask-grow: must be within 0..", calib::kMaxRerankMaskGrow));
  }
  VICX_ASSIGN_OR_RETURN(const std::unique_ptr<ReferenceStore> store,
                        ReferenceStore::Open(o.store_dir, /*verify_checksums=*/true));
  VICX_ASSIGN_OR_RETURN(const std::unique_ptr<v2t::Engine> engine,
                        v2t::Engine::Load(o.model_dir, store->encoder_id()));
  // The head stays as it is; the gate in place (if any) is replaced, so it is not read.
  VICX_ASSIGN_OR_RETURN(calib::Calibration calibration, calib::ReadCalibration(o.model_dir));
  calib::Calibration without_gate = calibration;
  without_gate.gate = calib::ContextGate();
  VICX_ASSIGN_OR_RETURN(const std::unique_ptr<Translator> translator,
                        Translator::Create(store.get(), engine.get(), without_gate));
  const Translator& tr = *translator;
  const int max_refs = tr.engine().meta().arch.max_refs;
  calib::ContextGate wanted;  // checked now, not after the whole validation set was read
  wanted.enabled = true;
  wanted.rerank_spill_weight = o.rerank_candidates > 0 ? o.rerank_spill_weight : 0.0;
  if (absl::Status st = calib::ValidateSpillLayout(wanted, tr.engine().meta().layout); !st.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--rerank-spill-weight: ", st.message(), " (pass 0)"));
  }
  wanted.rerank_mask_grow = o.rerank_candidates > 0 ? o.rerank_mask_grow : 0;
  if (wanted.rerank_mask_grow > 0 && store->mask_width() == 0) {
    return absl::InvalidArgumentError(
        "--rerank-mask-grow: the store keeps no arm masks to re-rank on (rebuild it with `vicx "
        "index build`, or pass 0 to re-rank on the patch grids)");
  }
  if (o.num_refs < 1 || o.num_refs > max_refs)
    return absl::InvalidArgumentError(absl::StrCat("--refs: must be within 1..", max_refs));

  struct Job {
    std::string dataset, episode;
  };
  std::vector<Job> jobs;
  for (const std::string& d : o.datasets) {
    VICX_ASSIGN_OR_RETURN(DatasetManifest man, ReadManifest(d));
    for (const EpisodeMeta& e : man.episodes) jobs.push_back({d, e.id});
  }
  if (jobs.empty()) return absl::InvalidArgumentError("--datasets: no episodes");

  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("calibrate", int64_t(jobs.size()), 0);
  std::vector<double> similarity, distance;
  for (const Job& job : jobs) {
    VICX_ASSIGN_OR_RETURN(const EncodedVideo video, EncodeEpisode(tr, job.dataset, job.episode));
    TranslateOptions ungated;
    ungated.num_refs = o.num_refs;
    ungated.filter.exclude_episodes = {job.episode};  // should the episode be in the store
    ungated.search_threads = o.threads;
    ungated.keep_refs = true;
    ungated.context_gate = false;  // the nearest references and the network's own output
    VICX_ASSIGN_OR_RETURN(const Translation t, tr.Translate(video, ungated));
    const std::vector<RobotState> knn = tr.KnnStates(t.refs);
    for (size_t i = 0; i < t.refs.size(); ++i) {
      if (t.refs[i].empty()) continue;
      similarity.push_back(calib::MeanSimilarity(t.refs[i]));
      distance.push_back(HandDistance(t.states[i], knn[i]));
    }
    if (progress) progress->Advance(1, int64_t(video.features.size()));
  }
  if (progress) progress->Finish();
  if (similarity.empty())
    return absl::InvalidArgumentError("--datasets: no frame found references");
  std::sort(similarity.begin(), similarity.end());
  std::sort(distance.begin(), distance.end());

  GateCalibration c;
  c.frames = int64_t(similarity.size());
  c.median_similarity = SortedLinearQuantile(similarity, 0.5);
  c.gate.enabled = true;
  c.gate.zero_similarity = SortedLinearQuantile(similarity, o.zero_percentile / 100.0);
  c.gate.full_similarity = SortedLinearQuantile(similarity, o.full_percentile / 100.0);
  c.gate.rerank_candidates = o.rerank_candidates;
  c.gate.rerank_spill_weight = wanted.rerank_spill_weight;
  c.gate.rerank_mask_grow = wanted.rerank_mask_grow;
  c.median_distance_m = SortedLinearQuantile(distance, 0.5);
  std::string agreement;
  if (o.agreement) {
    c.gate.full_distance_m = SortedLinearQuantile(distance, o.full_distance_percentile / 100.0);
    c.gate.zero_distance_m = SortedLinearQuantile(distance, o.zero_distance_percentile / 100.0);
    if (!(c.gate.full_distance_m < c.gate.zero_distance_m)) {
      return absl::FailedPreconditionError(absl::StrCat(
          "the validation frames' network-to-references distances at percentiles ",
          o.full_distance_percentile, " and ", o.zero_distance_percentile, " are equal (",
          c.gate.zero_distance_m, " m): use more or more varied validation episodes"));
    }
    agreement = absl::StrFormat(
        ", and percentiles %g / %g of the distance between the network's hand and theirs",
        o.full_distance_percentile, o.zero_distance_percentile);
  }
  c.gate.calibration = absl::StrFormat(
      "vicx calibrate-gate: percentiles %g / %g of the mean similarity of %d references%s, over "
      "%lld frames of %s against %s",
      o.zero_percentile, o.full_percentile, o.num_refs, agreement, (long long)c.frames,
      absl::StrJoin(o.datasets, ","), o.store_dir);
  if (!(c.gate.zero_similarity < c.gate.full_similarity)) {
    return absl::FailedPreconditionError(
        absl::StrCat("the validation frames' similarities at percentiles ", o.zero_percentile,
                     " and ", o.full_percentile, " are equal (", c.gate.zero_similarity,
                     "): use more or more varied validation episodes"));
  }
  if (o.write) {
    calibration.gate = c.gate;
    calib::SetCalibratedStore(*store, &calibration);
    VICX_RETURN_IF_ERROR(calib::WriteCalibration(o.model_dir, calibration));
  }
  return c;
}

}  // namespace vicx
