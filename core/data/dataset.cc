#include "core/data/dataset.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <limits>
#include <set>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "core/base/file_util.h"
#include "core/base/npy.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

using nlohmann::json;

constexpr char kEpisodesDir[] = "episodes";
constexpr char kEpisodeJson[] = "episode.json";
constexpr char kStatesFile[] = "states.npy";

json MetaToJson(const EpisodeMeta& m) {
  json files = json::object();
  for (const auto& [name, sz] : m.files) files[name] = {{"size", sz.first}, {"sha256", sz.second}};
  return {{"id", m.id},
          {"task", m.task},
          {"embodiment", m.embodiment},
          {"seed", m.seed},
          {"camera", m.camera},
          {"width", m.width},
          {"height", m.height},
          {"num_frames", m.num_frames},
          {"success", m.success},
          {"success_step", m.success_step},
          {"has_rgb", m.has_rgb},
          {"has_mask", m.has_mask},
          {"state_layout", {"hand_x_m", "hand_y_m", "hand_z_m", "gripper_open"}},
          {"files", files}};
}

// Reads `key` of type T from `j`, or an error naming the file and the field. Integers must be
// JSON integers within T's range (no floats, no wrap-around).
template <typename T>
absl::Status Field(const json& j, const char* key, T* out, const std::string& where) {
  auto it = j.find(key);
  if (it == j.end()) return absl::DataLossError(absl::StrCat(where, ": missing field '", key, "'"));
  const auto wrong = [&](const char* why) {
    return absl::DataLossError(absl::StrCat(where, ": field '", key, "' ", why));
  };
  if constexpr (std::is_same_v<T, bool>) {
    if (!it->is_boolean()) return wrong("has the wrong type");
    *out = it->get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    if (!it->is_number_integer()) return wrong("has the wrong type");
    if (it->is_number_unsigned()) {
      const uint64_t v = it->get<uint64_t>();
      if (v > uint64_t(std::numeric_limits<T>::max())) return wrong("is out of range");
      *out = T(v);
    } else {
      const int64_t v = it->get<int64_t>();
      if (v < int64_t(std::numeric_limits<T>::min()) ||
          (v > 0 && uint64_t(v) > uint64_t(std::numeric_limits<T>::max()))) {
        return wrong("is out of range");
      }
      *out = T(v);
    }
  } else {
    if (!it->is_string()) return wrong("has the wrong type");
    *out = it->get<std::string>();
  }
  return absl::OkStatus();
}

// JSON text for files we write; invalid UTF-8 (e.g. a Latin-1 path) is replaced, not thrown.
std::string Dump(const json& j) { return j.dump(1, ' ', false, json::error_handler_t::replace); }

absl::StatusOr<EpisodeMeta> MetaFromJson(const json& j, const std::string& where) {
  if (!j.is_object()) return absl::DataLossError(absl::StrCat(where, ": not a JSON object"));
  EpisodeMeta m;
  VICX_RETURN_IF_ERROR(Field(j, "id", &m.id, where));
  VICX_RETURN_IF_ERROR(Field(j, "task", &m.task, where));
  VICX_RETURN_IF_ERROR(Field(j, "embodiment", &m.embodiment, where));
  VICX_RETURN_IF_ERROR(Field(j, "seed", &m.seed, where));
  VICX_RETURN_IF_ERROR(Field(j, "camera", &m.camera, where));
  VICX_RETURN_IF_ERROR(Field(j, "width", &m.width, where));
  VICX_RETURN_IF_ERROR(Field(j, "height", &m.height, where));
  VICX_RETURN_IF_ERROR(Field(j, "num_frames", &m.num_frames, where));
  VICX_RETURN_IF_ERROR(Field(j, "success", &m.success, where));
  VICX_RETURN_IF_ERROR(Field(j, "success_step", &m.success_step, where));
  VICX_RETURN_IF_ERROR(Field(j, "has_rgb", &m.has_rgb, where));
  if (j.contains("has_mask")) VICX_RETURN_IF_ERROR(Field(j, "has_mask", &m.has_mask, where));
  if (m.num_frames < 0 || m.num_frames > kMaxEpisodeFrames || m.width <= 0 || m.height <= 0 ||
      m.width > kMaxImageSide || m.height > kMaxImageSide) {
    return absl::DataLossError(absl::StrCat(where, ": num_frames/width/height out of range"));
  }
  if (auto it = j.find("files"); it != j.end() && it->is_object()) {
    for (const auto& [name, v] : it->items()) {
      uint64_t size;
      std::string sha;
      VICX_RETURN_IF_ERROR(Field(v, "size", &size, absl::StrCat(where, " files[", name, "]")));
      VICX_RETURN_IF_ERROR(Field(v, "sha256", &sha, absl::StrCat(where, " files[", name, "]")));
      if (name.find("..") != std::string::npos || (!name.empty() && name[0] == '/')) {
        return absl::DataLossError(
            absl::StrCat(where, ": file name '", name, "' leaves the episode"));
      }
      m.files[name] = {size, sha};
    }
  }
  return m;
}

absl::StatusOr<json> ParseJsonFile(const std::string& path) {
  VICX_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::DataLossError(absl::StrCat("'", path, "' is not valid JSON"));
  return j;
}

std::string FramePath(const std::string& dir, const char* kind, int i) {
  return absl::StrFormat("%s/%s/%06d.png", dir, kind, i);
}

}  // namespace

std::string EpisodeId(const std::string& task, const std::string& embodiment, uint64_t seed) {
  // Ids are directory names: a family arm's "family:SEED" is written "family-SEED".
  return absl::StrFormat("%s-%s-s%06d", task, absl::StrReplaceAll(embodiment, {{":", "-"}}), seed);
}

absl::StatusOr<EpisodeWriter> EpisodeWriter::Begin(const std::string& dataset_dir,
                                                   EpisodeMeta meta) {
  EpisodeWriter w;
  const std::string episodes = JoinPath(dataset_dir, kEpisodesDir);
  w.final_dir_ = JoinPath(episodes, meta.id);
  w.tmp_dir_ = JoinPath(episodes, absl::StrCat(".tmp-", meta.id));
  if (PathExists(w.final_dir_)) {
    return absl::AlreadyExistsError(absl::StrCat("episode '", meta.id, "' already exists"));
  }
  VICX_RETURN_IF_ERROR(RemoveAll(w.tmp_dir_));  // leftovers of an interrupted run
  VICX_RETURN_IF_ERROR(MakeDirs(JoinPath(w.tmp_dir_, "arm")));
  if (meta.has_rgb) VICX_RETURN_IF_ERROR(MakeDirs(JoinPath(w.tmp_dir_, "rgb")));
  if (meta.has_mask) VICX_RETURN_IF_ERROR(MakeDirs(JoinPath(w.tmp_dir_, "mask")));
  meta.num_frames = 0;
  meta.files.clear();
  w.meta_ = std::move(meta);
  return w;
}

EpisodeWriter::EpisodeWriter(EpisodeWriter&& o) noexcept
    : tmp_dir_(std::move(o.tmp_dir_)),
      final_dir_(std::move(o.final_dir_)),
      meta_(std::move(o.meta_)),
      states_(std::move(o.states_)),
      committed_(o.committed_) {
  o.committed_ = true;  // the moved-from writer owns nothing
}

EpisodeWriter::~EpisodeWriter() {
  if (!committed_ && !tmp_dir_.empty()) (void)RemoveAll(tmp_dir_);
}

absl::Status EpisodeWriter::WriteTracked(const std::string& rel, const std::string& bytes) {
  // The whole directory becomes visible atomically on Commit, so plain writes suffice here.
  VICX_RETURN_IF_ERROR(WriteFilePlain(JoinPath(tmp_dir_, rel), bytes));
  meta_.files[rel] = {bytes.size(), Sha256Hex(bytes)};
  return absl::OkStatus();
}

absl::Status EpisodeWriter::AddFrame(const Image& arm_only, const Image* rgb, const Image* mask,
                                     const RobotState& state) {
  if (committed_) return absl::FailedPreconditionError("episode already committed");
  if (arm_only.width != meta_.width || arm_only.height != meta_.height || arm_only.channels != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("arm-only frame ", meta_.num_frames, " is ", arm_only.width, "x",
                     arm_only.height, ", episode is ", meta_.width, "x", meta_.height));
  }
  if ((rgb != nullptr) != meta_.has_rgb) {
    return absl::InvalidArgumentError("rgb frames must be given for every frame or for none");
  }
  if (rgb && (rgb->width != meta_.width || rgb->height != meta_.height || rgb->channels != 3)) {
    return absl::InvalidArgumentError(
        absl::StrCat("rgb frame ", meta_.num_frames, " does not match the episode's size"));
  }
  if ((mask != nullptr) != meta_.has_mask) {
    return absl::InvalidArgumentError("masks must be given for every frame or for none");
  }
  if (mask && (mask->width != meta_.width || mask->height != meta_.height || mask->channels != 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("mask ", meta_.num_frames, " is not one channel of the episode's size"));
  }
  if (meta_.num_frames >= kMaxEpisodeFrames) {
    return absl::OutOfRangeError(absl::StrCat("episode exceeds ", kMaxEpisodeFrames, " frames"));
  }
  const int i = meta_.num_frames;
  VICX_ASSIGN_OR_RETURN(std::string arm_png, EncodePng(arm_only, 1));
  VICX_RETURN_IF_ERROR(WriteTracked(absl::StrFormat("arm/%06d.png", i), arm_png));
  if (rgb) {
    VICX_ASSIGN_OR_RETURN(std::string rgb_png, EncodePng(*rgb, 1));
    VICX_RETURN_IF_ERROR(WriteTracked(absl::StrFormat("rgb/%06d.png", i), rgb_png));
  }
  if (mask) {
    VICX_ASSIGN_OR_RETURN(std::string mask_png, EncodePng(*mask, 1));
    VICX_RETURN_IF_ERROR(WriteTracked(absl::StrFormat("mask/%06d.png", i), mask_png));
  }
  states_.insert(states_.end(), state.begin(), state.end());
  ++meta_.num_frames;
  return absl::OkStatus();
}

absl::Status EpisodeWriter::Commit(bool success, int success_step) {
  if (committed_) return absl::FailedPreconditionError("episode already committed");
  meta_.success = success;
  meta_.success_step = success_step;
  VICX_RETURN_IF_ERROR(
      WriteTracked(kStatesFile, NpyEncode(NpyFromFloats(states_, {meta_.num_frames, kStateDim}))));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(tmp_dir_, kEpisodeJson), Dump(MetaToJson(meta_))));
  // One filesystem sync per episode instead of one fsync per frame file; a write-back error
  // (full disk, I/O error) surfaces here and the episode is not committed.
  const int dfd = ::open(tmp_dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) return absl::InternalError(absl::StrCat("cannot open '", tmp_dir_, "' to sync it"));
  const int rc = ::syncfs(dfd);
  ::close(dfd);
  if (rc != 0) {
    return absl::DataLossError(
        absl::StrCat("sync of '", tmp_dir_, "' failed: ", std::strerror(errno)));
  }
  VICX_RETURN_IF_ERROR(RenameDir(tmp_dir_, final_dir_));
  committed_ = true;
  return absl::OkStatus();
}

std::string Episode::ArmFramePath(int i) const { return FramePath(dir, "arm", i); }
std::string Episode::RgbFramePath(int i) const { return FramePath(dir, "rgb", i); }
std::string Episode::MaskFramePath(int i) const { return FramePath(dir, "mask", i); }

absl::StatusOr<Image> ReadModelFrame(const Episode& ep, int i, bool mask) {
  if (!mask || !ep.meta.has_mask) return ReadPng(ep.ArmFramePath(i));
  VICX_ASSIGN_OR_RETURN(Image m, ReadPng(ep.MaskFramePath(i)));
  if (m.channels != 1) {
    return absl::DataLossError(absl::StrCat(ep.MaskFramePath(i), ": a mask has one channel"));
  }
  return m;
}

absl::StatusOr<Episode> ReadEpisode(const std::string& episode_dir, Verify verify) {
  const std::string meta_path = JoinPath(episode_dir, kEpisodeJson);
  VICX_ASSIGN_OR_RETURN(json j, ParseJsonFile(meta_path));
  Episode ep;
  ep.dir = episode_dir;
  VICX_ASSIGN_OR_RETURN(ep.meta, MetaFromJson(j, meta_path));
  // Exactly states.npy, arm/%06d.png for every frame and, with rgb and masks, rgb/%06d.png and
  // mask/%06d.png.
  const int64_t expected_files =
      int64_t(ep.meta.num_frames) * (1 + int(ep.meta.has_rgb) + int(ep.meta.has_mask)) + 1;
  if (int64_t(ep.meta.files.size()) != expected_files || !ep.meta.files.count(kStatesFile)) {
    return absl::DataLossError(absl::StrCat(meta_path, ": lists ", ep.meta.files.size(),
                                            " files, expected ", expected_files));
  }
  for (int i = 0; i < ep.meta.num_frames; ++i) {
    for (const char* kind : {"arm", "rgb", "mask"}) {
      if ((kind[0] == 'r' && !ep.meta.has_rgb) || (kind[0] == 'm' && !ep.meta.has_mask)) continue;
      const std::string rel = absl::StrFormat("%s/%06d.png", kind, i);
      if (!ep.meta.files.count(rel)) {
        return absl::DataLossError(absl::StrCat(meta_path, ": does not list '", rel, "'"));
      }
    }
  }
  for (const auto& [rel, size_sha] : ep.meta.files) {
    const std::string path = JoinPath(episode_dir, rel);
    std::error_code ec;
    const uint64_t size = std::filesystem::file_size(path, ec);
    if (ec) return absl::DataLossError(absl::StrCat("episode file '", path, "' is missing"));
    if (size != size_sha.first) {
      return absl::DataLossError(absl::StrCat("episode file '", path, "' is ", size,
                                              " bytes, episode.json says ", size_sha.first));
    }
    if (verify == Verify::kChecksums) {
      VICX_ASSIGN_OR_RETURN(std::string sha, Sha256File(path));
      if (sha != size_sha.second) {
        return absl::DataLossError(
            absl::StrCat("episode file '", path, "' fails its sha256 check"));
      }
    }
  }
  VICX_ASSIGN_OR_RETURN(std::string npy_bytes, ReadFile(JoinPath(episode_dir, kStatesFile)));
  auto npy = NpyDecode(npy_bytes);
  if (!npy.ok())
    return absl::DataLossError(absl::StrCat(episode_dir, "/states.npy: ", npy.status().message()));
  if (npy->shape != std::vector<int64_t>{ep.meta.num_frames, kStateDim}) {
    return absl::DataLossError(absl::StrCat(episode_dir, "/states.npy has the wrong shape"));
  }
  VICX_ASSIGN_OR_RETURN(std::vector<float> flat, NpyToFloats(*npy));
  ep.states.resize(ep.meta.num_frames);
  for (int i = 0; i < ep.meta.num_frames; ++i) {
    for (int k = 0; k < kStateDim; ++k) ep.states[i][k] = flat[size_t(i) * kStateDim + k];
  }
  return ep;
}

absl::StatusOr<DatasetManifest> WriteManifest(const std::string& dataset_dir,
                                              const std::string& plan_json,
                                              const std::vector<std::string>& names) {
  const std::string episodes_dir = JoinPath(dataset_dir, kEpisodesDir);
  DatasetManifest man;
  man.plan_json = plan_json;
  json eps = json::array();
  for (const std::string& name : names) {
    const std::string dir = JoinPath(episodes_dir, name);
    VICX_ASSIGN_OR_RETURN(Episode ep, ReadEpisode(dir, Verify::kSizes));
    if (ep.meta.id != name) {
      return absl::DataLossError(
          absl::StrCat(dir, ": episode.json id '", ep.meta.id, "' does not match"));
    }
    if (man.episodes.empty()) {
      man.camera = ep.meta.camera;
      man.width = ep.meta.width;
      man.height = ep.meta.height;
    } else if (ep.meta.width != man.width || ep.meta.height != man.height ||
               ep.meta.camera != man.camera) {
      return absl::FailedPreconditionError(
          absl::StrCat(dir, ": camera or resolution differs from the rest of the dataset"));
    }
    VICX_ASSIGN_OR_RETURN(std::string sha, Sha256File(JoinPath(dir, kEpisodeJson)));
    man.episode_json_sha256[name] = sha;
    man.frames_per_task[ep.meta.task] += ep.meta.num_frames;
    man.total_frames += ep.meta.num_frames;
    eps.push_back({{"id", ep.meta.id},
                   {"task", ep.meta.task},
                   {"embodiment", ep.meta.embodiment},
                   {"seed", ep.meta.seed},
                   {"num_frames", ep.meta.num_frames},
                   {"success", ep.meta.success},
                   {"episode_json_sha256", sha}});
    ep.meta.files.clear();
    man.episodes.push_back(std::move(ep.meta));
  }
  json counts = json::object();
  std::map<std::string, int> eps_per_task;
  for (const auto& m : man.episodes) ++eps_per_task[m.task];
  for (const auto& [task, frames] : man.frames_per_task) {
    counts[task] = {{"episodes", eps_per_task[task]}, {"frames", frames}};
  }
  json plan = json::parse(plan_json.empty() ? "{}" : plan_json, nullptr, false);
  json doc = {{"format", kDatasetFormat},
              {"version", kDatasetVersion},
              {"camera", man.camera},
              {"width", man.width},
              {"height", man.height},
              {"state_layout", {"hand_x_m", "hand_y_m", "hand_z_m", "gripper_open"}},
              {"num_episodes", man.episodes.size()},
              {"num_frames", man.total_frames},
              {"counts", counts},
              {"plan", plan.is_discarded() ? json::object() : plan},
              {"episodes", eps}};
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dataset_dir, "manifest.json"), Dump(doc)));
  return man;
}

absl::StatusOr<DatasetManifest> ReadManifest(const std::string& dataset_dir) {
  const std::string path = JoinPath(dataset_dir, "manifest.json");
  VICX_ASSIGN_OR_RETURN(json doc, ParseJsonFile(path));
  if (!doc.is_object()) return absl::DataLossError(absl::StrCat(path, ": not a JSON object"));
  std::string format;
  VICX_RETURN_IF_ERROR(Field(doc, "format", &format, path));
  if (format != kDatasetFormat) {
    return absl::DataLossError(
        absl::StrCat(path, ": field 'format' is '", format, "', expected '", kDatasetFormat, "'"));
  }
  DatasetManifest man;
  VICX_RETURN_IF_ERROR(Field(doc, "version", &man.version, path));
  if (man.version != kDatasetVersion) {
    return absl::FailedPreconditionError(absl::StrCat(path, ": dataset version ", man.version,
                                                      " is not supported (this build reads ",
                                                      kDatasetVersion, ")"));
  }
  VICX_RETURN_IF_ERROR(Field(doc, "camera", &man.camera, path));
  VICX_RETURN_IF_ERROR(Field(doc, "width", &man.width, path));
  VICX_RETURN_IF_ERROR(Field(doc, "height", &man.height, path));
  int64_t num_episodes = 0;
  VICX_RETURN_IF_ERROR(Field(doc, "num_episodes", &num_episodes, path));
  VICX_RETURN_IF_ERROR(Field(doc, "num_frames", &man.total_frames, path));
  auto eps = doc.find("episodes");
  if (eps == doc.end() || !eps->is_array()) {
    return absl::DataLossError(absl::StrCat(path, ": field 'episodes' is missing or not a list"));
  }
  if (int64_t(eps->size()) != num_episodes) {
    return absl::DataLossError(absl::StrCat(path, ": 'num_episodes' is ", num_episodes, " but ",
                                            eps->size(), " episodes are listed"));
  }
  int64_t frames = 0;
  for (size_t i = 0; i < eps->size(); ++i) {
    const json& e = (*eps)[i];
    const std::string where = absl::StrCat(path, " episodes[", i, "]");
    if (!e.is_object()) return absl::DataLossError(absl::StrCat(where, ": not an object"));
    EpisodeMeta m;
    std::string sha;
    VICX_RETURN_IF_ERROR(Field(e, "id", &m.id, where));
    VICX_RETURN_IF_ERROR(Field(e, "task", &m.task, where));
    VICX_RETURN_IF_ERROR(Field(e, "embodiment", &m.embodiment, where));
    VICX_RETURN_IF_ERROR(Field(e, "seed", &m.seed, where));
    VICX_RETURN_IF_ERROR(Field(e, "num_frames", &m.num_frames, where));
    VICX_RETURN_IF_ERROR(Field(e, "success", &m.success, where));
    VICX_RETURN_IF_ERROR(Field(e, "episode_json_sha256", &sha, where));
    if (m.id.empty() || m.id.find('/') != std::string::npos ||
        m.id.find("..") != std::string::npos) {
      return absl::DataLossError(absl::StrCat(where, ": bad episode id '", m.id, "'"));
    }
    if (man.episode_json_sha256.count(m.id)) {
      return absl::DataLossError(absl::StrCat(where, ": episode id '", m.id, "' is listed twice"));
    }
    const std::string ep_json =
        JoinPath(JoinPath(JoinPath(dataset_dir, kEpisodesDir), m.id), kEpisodeJson);
    auto disk_sha = Sha256File(ep_json);
    if (!disk_sha.ok())
      return absl::DataLossError(absl::StrCat(where, ": ", disk_sha.status().message()));
    if (*disk_sha != sha) {
      return absl::DataLossError(
          absl::StrCat(where, ": '", ep_json, "' does not match its sha256 in the manifest"));
    }
    m.camera = man.camera;
    m.width = man.width;
    m.height = man.height;
    frames += m.num_frames;
    man.frames_per_task[m.task] += m.num_frames;
    man.episode_json_sha256[m.id] = sha;
    man.episodes.push_back(std::move(m));
  }
  if (frames != man.total_frames) {
    return absl::DataLossError(absl::StrCat(path, ": 'num_frames' is ", man.total_frames,
                                            " but the episodes add up to ", frames));
  }
  // Per-task counts must agree with the episode list.
  std::map<std::string, int64_t> episodes_per_task;
  for (const auto& m : man.episodes) ++episodes_per_task[m.task];
  auto counts = doc.find("counts");
  if (counts == doc.end() || !counts->is_object()) {
    return absl::DataLossError(absl::StrCat(path, ": field 'counts' is missing or not an object"));
  }
  if (counts->size() != man.frames_per_task.size()) {
    return absl::DataLossError(absl::StrCat(path, ": 'counts' lists ", counts->size(),
                                            " tasks, the episodes have ",
                                            man.frames_per_task.size()));
  }
  for (const auto& [task, frames] : man.frames_per_task) {
    const std::string where = absl::StrCat(path, " counts[", task, "]");
    auto c = counts->find(task);
    if (c == counts->end() || !c->is_object())
      return absl::DataLossError(absl::StrCat(where, ": missing"));
    int64_t n_eps = 0, n_frames = 0;
    VICX_RETURN_IF_ERROR(Field(*c, "episodes", &n_eps, where));
    VICX_RETURN_IF_ERROR(Field(*c, "frames", &n_frames, where));
    if (n_eps != episodes_per_task[task] || n_frames != frames) {
      return absl::DataLossError(absl::StrCat(where, ": does not add up (", n_eps, " episodes, ",
                                              n_frames, " frames; the list has ",
                                              episodes_per_task[task], " and ", frames, ")"));
    }
  }
  if (auto plan = doc.find("plan"); plan != doc.end()) man.plan_json = Dump(*plan);
  return man;
}

absl::StatusOr<DatasetManifest> VerifyDataset(const std::string& dataset_dir, Verify verify) {
  VICX_ASSIGN_OR_RETURN(DatasetManifest man, ReadManifest(dataset_dir));
  for (const EpisodeMeta& e : man.episodes) {
    VICX_ASSIGN_OR_RETURN(Episode ep,
                          ReadEpisode(JoinPath(JoinPath(dataset_dir, kEpisodesDir), e.id), verify));
    const EpisodeMeta& m = ep.meta;
    if (m.id != e.id || m.task != e.task || m.embodiment != e.embodiment || m.seed != e.seed ||
        m.num_frames != e.num_frames || m.success != e.success) {
      return absl::DataLossError(
          absl::StrCat("episode '", e.id, "': episode.json disagrees with manifest.json"));
    }
    if (m.camera != man.camera || m.width != man.width || m.height != man.height) {
      return absl::DataLossError(
          absl::StrCat("episode '", e.id, "': camera or size differs from manifest.json"));
    }
  }
  return man;
}

}  // namespace vicx
