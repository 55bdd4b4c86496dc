// What the server serves at one time: a verified model, a verified store and the translator
// over both, and the learned arm segmenter when there is one, loaded together so that a reload
// replaces them together.
//
// Requests take a shared_ptr to the current bundle when they start, so a hot reload (SIGHUP or
// the Reload RPC) swaps in a new bundle while in-flight requests finish on the old one, which
// is freed when the last of them is done.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "core/ann/ann_index.h"
#include "core/data/store.h"
#include "core/segmenter/arm_segmenter.h"
#include "core/translator/translator.h"
#include "core/v2t/engine.h"

namespace vicx::server {

struct ServingBundle {
  std::string model_dir, store_dir;
  std::shared_ptr<const v2t::Engine> engine;
  std::unique_ptr<const ReferenceStore> store;
  std::unique_ptr<const AnnIndex> ann;  // null: exact search
  std::unique_ptr<const Translator> translator;
  std::string model_id;  // calib::ModelId: the weights' and the calibration's identity
  std::string store_id;  // ReferenceStore::id()
  std::shared_ptr<const ArmSegmenter> segmenter;  // null: none (METHOD_LEARNED is refused)
  std::string segmenter_dir, segmenter_json;      // its directory and segmenter.json
  int64_t loaded_unix_ms = 0;
};

struct BundlePaths {
  std::string model_dir, store_dir;
  std::string ann_index;  // an AnnIndex file built from this store (vicx index ann); empty: exact
  int ann_ef_search = kServingEfSearch;
  std::string segmenter_dir;  // a learned arm segmenter's directory; empty: none
};

// Loads and verifies all of them (the store's shard checksums included; an ANN index must have
// been built from this very store; the model's calibration.json with it) and checks that the
// model was trained on the store's encoder; the segmenter's weights are checked as they load.
// Errors say which part failed and why.
absl::StatusOr<std::shared_ptr<const ServingBundle>> LoadServingBundle(const BundlePaths& paths);

}  // namespace vicx::server
