#include "client/model/calibrate_agreement.h"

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

absl::StatusOr<AgreementCalibration> CalibrateAgreement(const CalibrateAgreementOptions& o) {
  if (o.datasets.empty()) return absl::InvalidArgumentError("--datasets: at least one is needed");
  if (!(o.percentile > 0 && o.percentile <= 100)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--percentile: ", o.percentile, " is outside (0, 100]"));
  }
  if (!(o.margin >= 0 && o.margin <= 10)) {
    return absl::InvalidArgumentError(absl::StrCat("--margin: ", o.margin, " is outside 0..10"));
  }
  if (o.threads < 1 || o.threads > 64)
    return absl::InvalidArgumentError("--threads: must be within 1..64");
  VICX_ASSIGN_OR_RETURN(const std::unique_ptr<ReferenceStore> store,
                        ReferenceStore::Open(o.store_dir, /*verify_checksums=*/true));
  VICX_ASSIGN_OR_RETURN(const std::unique_ptr<v2t::Engine> engine,
                        v2t::Engine::Load(o.model_dir, store->encoder_id()));
  VICX_ASSIGN_OR_RETURN(calib::Calibration calibration, calib::ReadCalibration(o.model_dir));
  VICX_ASSIGN_OR_RETURN(const std::unique_ptr<Translator> translator,
                        Translator::Create(store.get(), engine.get(), calibration));
  const Translator& tr = *translator;
  const int max_refs = tr.engine().meta().arch.max_refs;
  if (o.num_refs < 1 || o.num_refs > max_refs)
    return absl::InvalidArgumentError(absl::StrCat("--refs: must be within 1..", max_refs));

  struct Job {
    size_t dataset;
    std::string episode;
  };
  std::vector<Job> jobs;
  for (size_t d = 0; d < o.datasets.size(); ++d) {
    VICX_ASSIGN_OR_RETURN(DatasetManifest man, ReadManifest(o.datasets[d]));
    for (const EpisodeMeta& e : man.episodes) jobs.push_back({d, e.id});
  }
  if (jobs.empty()) return absl::InvalidArgumentError("--datasets: no episodes");

  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("calibrate", int64_t(jobs.size()), 0);
  std::vector<std::vector<double>> medians(o.datasets.size());
  for (const Job& job : jobs) {
    VICX_ASSIGN_OR_RETURN(const EncodedVideo video,
                          EncodeEpisode(tr, o.datasets[job.dataset], job.episode));
    TranslateOptions network;
    network.num_refs = o.num_refs;
    network.filter.exclude_episodes = {job.episode};  // should the episode be in the store
    network.search_threads = o.threads;
    network.context_gate = false;  // the network's own answers, and every window's median
    VICX_ASSIGN_OR_RETURN(const Translation t, tr.Translate(video, network));
    std::vector<double>& m = medians[job.dataset];
    m.insert(m.end(), t.window_median_m.begin(), t.window_median_m.end());
    if (progress) progress->Advance(1, int64_t(video.features.size()));
  }
  if (progress) progress->Finish();

  AgreementCalibration c;
  std::vector<double> all;
  for (size_t d = 0; d < o.datasets.size(); ++d) {
    std::vector<double>& m = medians[d];
    std::sort(m.begin(), m.end());
    c.datasets.push_back({o.datasets[d], int64_t(m.size()), SortedLinearQuantile(m, 0.5),
                          SortedLinearQuantile(m, 0.99), m.empty() ? 0.0 : m.back()});
    all.insert(all.end(), m.begin(), m.end());
  }
  if (all.empty()) return absl::InvalidArgumentError("--datasets: no window found references");
  std::sort(all.begin(), all.end());
  c.check.enabled = true;
  c.check.max_median_m = SortedLinearQuantile(all, o.percentile / 100.0) * (1 + o.margin);
  c.check.calibration = absl::StrFormat(
      "vicx calibrate-agreement: percentile %g of the median network-to-references distance of "
      "%lld windows (%d references a frame) of %s against %s, times %g",
      o.percentile, (long long)all.size(), o.num_refs, absl::StrJoin(o.datasets, ","), o.store_dir,
      1 + o.margin);
  if (absl::Status st = calib::ValidateWindowAgreement(c.check); !st.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("the validation windows give no usable limit (", st.message(),
                     "): use more or more varied validation episodes"));
  }
  if (o.write) {
    calibration.window = c.check;
    VICX_RETURN_IF_ERROR(calib::WriteCalibration(o.model_dir, calibration));
  }
  return c;
}

}  // namespace vicx
