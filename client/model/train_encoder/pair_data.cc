#include "client/model/train_encoder/pair_data.h"

#include <algorithm>
#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "client/model/train/training_arms.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"
#include "core/encoders/pose_cnn.h"
#include "core/image/image.h"

namespace vicx::train {
namespace {

constexpr size_t kInput = size_t(kPoseCnnInput) * kPoseCnnInput;
constexpr size_t kTarget = size_t(kPoseCnnOutput) * kPoseCnnOutput;

struct Job {
  std::string dir;
  EpisodeMeta meta;
  size_t rollout = 0, arm = 0;
};

}  // namespace

absl::StatusOr<PairData> LoadPairData(const std::vector<std::string>& dataset_dirs,
                                      int frame_stride, int threads) {
  if (frame_stride < 1) return absl::InvalidArgumentError("--frame-stride: must be >= 1");
  // (task, seed) -> the episodes that render that rollout, one per arm.
  std::map<std::string, std::vector<Job>> by_rollout;
  std::set<std::string> arms;
  for (const std::string& dir : dataset_dirs) {
    VICX_ASSIGN_OR_RETURN(DatasetManifest man, ReadManifest(dir));
    for (const EpisodeMeta& e : man.episodes) {
      VICX_RETURN_IF_ERROR(CheckTrainingArm(e, "--data"));
      by_rollout[absl::StrCat(e.task, "-s", e.seed)].push_back({dir, e, 0, 0});
      arms.insert(e.embodiment);
    }
  }
  PairData data;
  data.arms.assign(arms.begin(), arms.end());
  std::vector<Job> jobs;
  for (auto& [key, eps] : by_rollout) {
    std::sort(eps.begin(), eps.end(),
              [](const Job& a, const Job& b) { return a.meta.embodiment < b.meta.embodiment; });
    eps.erase(std::unique(eps.begin(), eps.end(),
                          [](const Job& a, const Job& b) {
                            return a.meta.embodiment == b.meta.embodiment;
                          }),
              eps.end());
    if (eps.size() < 2 || eps[0].meta.embodiment != "canonical") continue;
    PairRollout r;
    r.key = key;
    r.rows.resize(eps.size());
    for (size_t a = 0; a < eps.size(); ++a) {
      eps[a].rollout = data.rollouts.size();
      eps[a].arm = a;
      jobs.push_back(eps[a]);
    }
    data.rollouts.push_back(std::move(r));
  }
  if (data.rollouts.empty()) {
    return absl::InvalidArgumentError(
        "--data: no rollout is rendered in canonical and another arm (collect with "
        "`vicx collect --embodiment canonical,family:1,...`)");
  }
  // Rows are laid out job by job, so each job knows where its frames go before any is read.
  std::vector<int64_t> first(jobs.size() + 1, 0);
  for (size_t j = 0; j < jobs.size(); ++j) {
    const int kept = (jobs[j].meta.num_frames + frame_stride - 1) / frame_stride;
    first[j + 1] = first[j] + kept;
  }
  data.rows = first.back();
  data.inputs.assign(size_t(data.rows) * kInput, 0.f);
  data.targets.assign(size_t(data.rows) * kTarget, 0.f);
  std::vector<std::vector<RobotState>> states(jobs.size());
  std::atomic<size_t> next{0};
  std::mutex mu;
  absl::Status error;
  auto work = [&] {
    for (size_t j; (j = next.fetch_add(1)) < jobs.size();) {
      absl::Status st = [&]() -> absl::Status {
        VICX_ASSIGN_OR_RETURN(
            Episode ep, ReadEpisode(JoinPath(JoinPath(jobs[j].dir, "episodes"), jobs[j].meta.id)));
        if (!ep.meta.has_mask) {
          return absl::InvalidArgumentError(absl::StrCat(
              "--data: episode '", ep.meta.id, "' has no masks (collect without --no-masks)"));
        }
        for (int i = 0, row = 0; i < int(ep.states.size()); i += frame_stride, ++row) {
          VICX_ASSIGN_OR_RETURN(Image mask, ReadModelFrame(ep, i, /*mask=*/true));
          const std::vector<float> in = PoseCnnInput(mask);
          std::copy(in.begin(), in.end(), &data.inputs[size_t(first[j] + row) * kInput]);
          if (jobs[j].arm == 0) {
            // The canonical arm as the silhouette encoder sees it: its arm-only frame.
            VICX_ASSIGN_OR_RETURN(Image arm, ReadPng(ep.ArmFramePath(i)));
            const std::vector<float> t = PoseCnnTarget(arm);
            std::copy(t.begin(), t.end(), &data.targets[size_t(first[j] + row) * kTarget]);
          }
          states[j].push_back(ep.states[size_t(i)]);
        }
        return absl::OkStatus();
      }();
      if (!st.ok()) {
        std::lock_guard<std::mutex> lock(mu);
        if (error.ok()) error = st;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, threads); ++t) pool.emplace_back(work);
  for (auto& th : pool) th.join();
  VICX_RETURN_IF_ERROR(error);
  for (size_t j = 0; j < jobs.size(); ++j) {
    PairRollout& r = data.rollouts[jobs[j].rollout];
    if (jobs[j].arm != 0) {
      // One rollout in several arms has one trajectory: anything else is not a pair. The
      // canonical episode is the job just before the rollout's first other arm.
      const std::vector<RobotState>& canonical = states[j - jobs[j].arm];
      bool same = states[j].size() == canonical.size();
      for (size_t i = 0; same && i < canonical.size(); ++i)
        same = HandDistance(states[j][i], canonical[i]) < 1e-5;
      if (!same) {
        return absl::InvalidArgumentError(
            absl::StrCat("--data: episode '", jobs[j].meta.id, "' does not follow the states of '",
                         r.key, "' in its other arms; it is not a cross-arm pair"));
      }
    }
    auto& rows = r.rows[jobs[j].arm];
    for (int64_t k = first[j]; k < first[j + 1]; ++k) rows.push_back(k);
  }
  spdlog::info("encoder data: {} rollouts in {} arms, {} frames", data.rollouts.size(),
               data.arms.size(), data.rows);
  return data;
}

void SamplePairs(const PairData& data, int pairs, Rng* rng, PairBatch* out) {
  auto below = [&](size_t n) { return size_t(rng->NextU64() % n); };
  out->pairs = pairs;
  out->inputs.resize(size_t(2 * pairs) * kInput);
  out->targets.resize(size_t(2 * pairs) * kTarget);
  for (int p = 0; p < pairs; ++p) {
    const PairRollout& r = data.rollouts[below(data.rollouts.size())];
    const size_t step = below(r.rows[0].size());
    const size_t a = below(r.rows.size());
    size_t b = below(r.rows.size() - 1);
    if (b >= a) ++b;
    const int64_t target = r.rows[0][step];
    for (int v = 0; v < 2; ++v) {
      const int64_t row = r.rows[v == 0 ? a : b][step];
      std::copy_n(&data.inputs[size_t(row) * kInput], kInput,
                  &out->inputs[size_t(2 * p + v) * kInput]);
      std::copy_n(&data.targets[size_t(target) * kTarget], kTarget,
                  &out->targets[size_t(2 * p + v) * kTarget]);
    }
  }
}

}  // namespace vicx::train
