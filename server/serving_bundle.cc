#include "server/serving_bundle.h"

#include <chrono>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"

namespace vicx::server {

absl::StatusOr<std::shared_ptr<const ServingBundle>> LoadServingBundle(const BundlePaths& paths) {
  const std::string& model_dir = paths.model_dir;
  const std::string& store_dir = paths.store_dir;
  auto b = std::make_shared<ServingBundle>();
  b->model_dir = model_dir;
  b->store_dir = store_dir;
  auto store = ReferenceStore::Open(store_dir, /*verify_checksums=*/true);
  if (!store.ok()) {
    return absl::Status(store.status().code(),
                        absl::StrCat("store ", store_dir, ": ", store.status().message()));
  }
  b->store = std::move(*store);
  auto engine = v2t::Engine::Load(model_dir, b->store->encoder_id());
  if (!engine.ok()) {
    return absl::Status(engine.status().code(),
                        absl::StrCat("model ", model_dir, ": ", engine.status().message()));
  }
  b->engine = std::move(*engine);
  auto calibration = calib::ReadCalibration(model_dir);
  if (!calibration.ok()) {
    return absl::Status(calibration.status().code(),
                        absl::StrCat("model ", model_dir, ": ", calibration.status().message()));
  }
  SearchFn search;
  if (!paths.ann_index.empty()) {
    AnnOptions ao;
    ao.ef_search = paths.ann_ef_search;
    ao.threads = 1;  // parallelism is across requests
    auto ann = AnnIndex::Load(paths.ann_index, *b->store, ao);
    if (!ann.ok()) {
      return absl::Status(ann.status().code(), absl::StrCat("ann index ", paths.ann_index, ": ",
                                                            ann.status().message()));
    }
    b->ann = std::move(*ann);
    search = b->ann->AsSearchFn();
  }
  auto tr = Translator::Create(b->store.get(), b->engine.get(), *std::move(calibration),
                               std::move(search));
  if (!tr.ok()) {
    return absl::Status(tr.status().code(), absl::StrCat("model ", model_dir, " with store ",
                                                         store_dir, ": ", tr.status().message()));
  }
  b->translator = std::move(*tr);
  if (!paths.segmenter_dir.empty()) {
    auto seg = ArmSegmenter::Load(paths.segmenter_dir);
    if (!seg.ok()) {
      return absl::Status(seg.status().code(), absl::StrCat("segmenter ", paths.segmenter_dir, ": ",
                                                            seg.status().message()));
    }
    b->segmenter = std::move(*seg);
    b->segmenter_dir = paths.segmenter_dir;
    // How it was made, when the trainer's record is there (the weights alone still serve).
    if (auto json = ReadFile(JoinPath(paths.segmenter_dir, kArmSegmenterJson)); json.ok()) {
      b->segmenter_json = *std::move(json);
    }
  }
  b->model_id = b->translator->model_id();
  b->store_id = b->store->id();
  b->loaded_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  return std::shared_ptr<const ServingBundle>(std::move(b));
}

}  // namespace vicx::server
