#include "server/test/tiny_bundle.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/base/file_util.h"
#include "core/base/status_macros.h"
#include "core/data/store.h"
#include "core/encoders/encoder.h"
#include "core/testing/v2t_test_util.h"
#include "core/v2t/model.h"

namespace vicx::server::testing {
namespace {

constexpr double kPi = 3.14159265358979;

// Hand position (pixels) and state of episode e at frame f.
void HandAt(int e, int f, int frames, int size, double* px, double* py, RobotState* s) {
  const double t = frames > 1 ? double(f) / (frames - 1) : 0.0;
  const double phase = 0.7 * e;
  *px = size * (0.2 + 0.6 * t);
  *py = size * (0.25 + 0.2 * std::sin(2 * kPi * t + phase) + 0.05 * e / kTinyEpisodes);
  (*s)[0] = float(-0.3 + 0.6 * t);
  (*s)[1] = float(0.6 + 0.1 * std::cos(phase));
  (*s)[2] = float(0.1 + 0.25 * (1.0 - *py / size));
  (*s)[3] = t > 0.5 ? 1.0f : 0.0f;
}

}  // namespace

Image TinyArmFrame(int episode, int frame, int frames, int size) {
  double px, py;
  RobotState s;
  HandAt(episode, frame, frames, size, &px, &py, &s);
  cv::Mat m(size, size, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Point base{size / 2, size - 4}, hand{int(px), int(py)};
  const cv::Point elbow((base.x + hand.x) / 2 - size / 8, (base.y + hand.y) / 2);
  cv::line(m, base, elbow, cv::Scalar(160, 20, 20), std::max(2, size / 12));
  cv::line(m, elbow, hand, cv::Scalar(160, 20, 20), std::max(2, size / 16));
  cv::circle(m, hand, std::max(2, size / 20), cv::Scalar(90, 90, 95), -1);
  Image img(size, size, 3);
  for (int y = 0; y < size; ++y) std::memcpy(img.row(y), m.ptr(y), size_t(size) * 3);
  return img;
}

absl::Status WriteTinyModel(const std::string& model_dir, const std::string& store_dir,
                            uint32_t seed) {
  VICX_ASSIGN_OR_RETURN(auto store, ReferenceStore::Open(store_dir));
  VICX_ASSIGN_OR_RETURN(auto enc, MakeEncoderFor(store->encoder_id()));
  v2t::ModelMeta m;
  m.arch = vicx::testing::TinyArch(store->image_dim());
  m.encoder_id = store->encoder_id();
  m.layout = {enc->grid_h(), enc->grid_w(), enc->patch_dim(), enc->global_dim()};
  m.bounds = store->bounds();
  m.training_json = R"({"preset":"test"})";
  m.git_revision = "test";
  return vicx::testing::WriteModelDir(model_dir, m, vicx::testing::RandomTensors(m.arch, seed));
}

absl::StatusOr<TinyBundle> MakeTinyBundle(const std::string& root, uint32_t model_seed,
                                          const std::string& encoder) {
  VICX_RETURN_IF_ERROR(MakeDirs(root));
  VICX_ASSIGN_OR_RETURN(auto enc, MakeEncoder(encoder));
  TinyBundle b;
  b.store_dir = JoinPath(root, "store");
  b.model_dir = JoinPath(root, "model");
  std::vector<StoreEpisode> episodes;
  std::vector<ShardData> shards(2);
  for (int e = 0; e < kTinyEpisodes; ++e) {
    b.episode_ids.push_back("ep" + std::to_string(e));
    episodes.push_back({b.episode_ids.back(), e % 2 ? "drawer-open" : "reach", "canonical"});
    ShardData& d = shards[size_t(e < kTinyEpisodes / 2 ? 0 : 1)];
    d.dim = enc->global_dim();
    d.patch_dim = enc->grid_h() * enc->grid_w() * enc->patch_dim();
    std::vector<Image> video;
    for (int f = 0; f < kTinyFrames; ++f) {
      video.push_back(TinyArmFrame(e, f, kTinyFrames));
      ImageFeatures feat;
      VICX_RETURN_IF_ERROR(enc->Encode(video.back(), &feat));
      double px, py;
      RobotState s;
      HandAt(e, f, kTinyFrames, 64, &px, &py, &s);
      d.features.insert(d.features.end(), feat.global.begin(), feat.global.end());
      d.patches.insert(d.patches.end(), feat.patches.begin(), feat.patches.end());
      d.states.insert(d.states.end(), s.begin(), s.end());
      d.episode.push_back(uint32_t(e));
      d.frame.push_back(uint32_t(f));
    }
    b.videos.push_back(std::move(video));
  }
  VICX_RETURN_IF_ERROR(WriteStore(b.store_dir, enc->id().ToString(), episodes, shards, {}));
  VICX_RETURN_IF_ERROR(WriteTinyModel(b.model_dir, b.store_dir, model_seed));
  return b;
}

}  // namespace vicx::server::testing
