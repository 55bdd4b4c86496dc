// The expert dataset: on-disk format, episode writer and reader.
//
// Layout (documented for Python users in docs/dataset-format.md):
//   DIR/manifest.json                  counts, plan, per-episode summary + episode.json sha256
//   DIR/episodes/<id>/episode.json     metadata + size and sha256 of every file of the episode
//   DIR/episodes/<id>/states.npy       float32 [L, 4]: hand x, y, z (m), gripper opening [0, 1]
//   DIR/episodes/<id>/arm/%06d.png     arm-only RGB frames (robot pixels, black elsewhere)
//   DIR/episodes/<id>/rgb/%06d.png     full RGB frames (optional)
//   DIR/episodes/<id>/mask/%06d.png    the renderer's robot mask, 1 channel, 255 robot (optional)
// An episode is written into DIR/episodes/.tmp-<id>/ and renamed into place when complete, so
// a directory under its final name is always whole; that is what makes collection resumable.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/image/image.h"

namespace vicx {

inline constexpr int kStateDim = 4;
using RobotState = std::array<float, kStateDim>;  // hand xyz (m), gripper opening in [0, 1]

// The distance between two states' hands (m), the gripper aside.
inline double HandDistance(const RobotState& a, const RobotState& b) {
  const double dx = double(a[0]) - b[0], dy = double(a[1]) - b[1], dz = double(a[2]) - b[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// Bound on one episode's length when reading outside files (the simulator caps at 501 frames).
inline constexpr int kMaxEpisodeFrames = 100000;

inline constexpr char kDatasetFormat[] = "vicx-dataset";
inline constexpr int kDatasetVersion = 1;

struct EpisodeMeta {
  std::string id;  // "<task>-<embodiment>-s<seed:06d>", a family arm's ":" written "-"
  std::string task;
  std::string embodiment;
  uint64_t seed = 0;
  std::string camera;
  int width = 0;
  int height = 0;
  int num_frames = 0;
  bool success = false;
  int success_step = -1;  // env step at which the task first succeeded, -1 if never
  bool has_rgb = false;
  // Each frame's exact robot mask beside it. The arm-only frame alone cannot tell a dark link
  // from the black background; the mask can. Episodes written without it read as false.
  bool has_mask = false;
  // file name (relative to the episode dir) -> {size, sha256}
  std::map<std::string, std::pair<uint64_t, std::string>> files;
};

std::string EpisodeId(const std::string& task, const std::string& embodiment, uint64_t seed);

// Writes one episode frame by frame into a temporary directory; Commit() renames it into place.
// Destroying an uncommitted writer removes the temporary directory.
class EpisodeWriter {
 public:
  static absl::StatusOr<EpisodeWriter> Begin(const std::string& dataset_dir, EpisodeMeta meta);
  EpisodeWriter(EpisodeWriter&&) noexcept;
  EpisodeWriter& operator=(EpisodeWriter&&) = delete;
  ~EpisodeWriter();

  // `rgb` and `mask` may be null; each must be given for every frame or for none, as the
  // meta's has_rgb and has_mask say. The mask is 1 channel: 255 robot, 0 elsewhere.
  absl::Status AddFrame(const Image& arm_only, const Image* rgb, const Image* mask,
                        const RobotState& state);
  absl::Status Commit(bool success, int success_step);

 private:
  EpisodeWriter() = default;
  absl::Status WriteTracked(const std::string& rel, const std::string& bytes);

  std::string tmp_dir_, final_dir_;
  EpisodeMeta meta_;
  std::vector<float> states_;
  bool committed_ = false;
};

// Reads one episode directory, checking episode.json and the files it lists.
struct Episode {
  EpisodeMeta meta;
  std::vector<RobotState> states;
  std::string dir;
  std::string ArmFramePath(int i) const;
  std::string RgbFramePath(int i) const;
  std::string MaskFramePath(int i) const;
};

// Frame `i` as a model's encoder is fed it: the robot mask when `mask` (an encoder that reads
// masks, ImageEncoder::reads_mask) and the episode has masks; the arm-only frame otherwise,
// from which such an encoder takes the non-black pixels, as encoders without masks do.
absl::StatusOr<Image> ReadModelFrame(const Episode& ep, int i, bool mask);

enum class Verify { kSizes, kChecksums };
absl::StatusOr<Episode> ReadEpisode(const std::string& episode_dir, Verify verify = Verify::kSizes);

struct DatasetManifest {
  int version = kDatasetVersion;
  std::string camera;
  int width = 0;
  int height = 0;
  std::vector<EpisodeMeta> episodes;  // files map left empty here; see ReadEpisode
  std::map<std::string, std::string> episode_json_sha256;  // id -> sha256 of its episode.json
  std::map<std::string, int64_t> frames_per_task;
  int64_t total_frames = 0;
  std::string plan_json;  // the collection plan that produced it (opaque JSON text)
};

// Verifies the committed episodes `episode_ids` under DIR/episodes (each must exist and match
// the others' camera and size) and writes DIR/manifest.json listing exactly them, atomically.
absl::StatusOr<DatasetManifest> WriteManifest(const std::string& dataset_dir,
                                              const std::string& plan_json,
                                              const std::vector<std::string>& episode_ids);

// Loads and validates DIR/manifest.json: format, version, field types, unique ids, that the
// totals and per-task counts add up, and that each episode.json on disk matches its recorded
// sha256. Errors name the file and the field.
absl::StatusOr<DatasetManifest> ReadManifest(const std::string& dataset_dir);

// ReadManifest, then ReadEpisode for every episode, checking that each episode.json agrees with
// its manifest entry (id, task, embodiment, seed, frames, success) and with the dataset's camera
// and size. kChecksums also hashes every file.
absl::StatusOr<DatasetManifest> VerifyDataset(const std::string& dataset_dir, Verify verify);

}  // namespace vicx
