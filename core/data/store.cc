#include "core/data/store.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/file_util.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/encoders/arm_mask.h"
#include "core/linalg/kernels.h"

namespace vicx {
namespace {

using nlohmann::json;

constexpr char kMagic[8] = {'V', 'I', 'C', 'X', 'S', 'H', 'D', '1'};
constexpr uint32_t kShardVersion = 2;
constexpr int kMaxDim = 65536;

struct ShardHeader {
  char magic[8];
  uint32_t version;
  uint32_t dtype;  // 0 f32, 1 f16
  uint64_t n;
  uint32_t dim;
  uint32_t patch_dim;
};
static_assert(sizeof(ShardHeader) == 32);

constexpr char kMaskMagic[8] = {'V', 'I', 'C', 'X', 'M', 'S', 'K', '1'};

struct MaskHeader {
  char magic[8];
  uint32_t width, height;  // the mask grid
  uint64_t n;
};
static_assert(sizeof(MaskHeader) == 24);

uint64_t MaskFileBytes(uint64_t n, int width, int height) {
  return sizeof(MaskHeader) + n * ArmMaskWords(width, height) * 8;
}

size_t ElemSize(FeatureDtype d) { return d == FeatureDtype::kF32 ? 4 : 2; }

uint64_t ShardBytes(uint64_t n, uint32_t dim, uint32_t patch_dim, FeatureDtype d) {
  return sizeof(ShardHeader) + n * (uint64_t(dim) + patch_dim) * ElemSize(d) + n * kStateDim * 4 +
         n * 4 + n * 4;
}

void AppendFeatures(const std::vector<float>& v, FeatureDtype dtype, std::string* out) {
  if (dtype == FeatureDtype::kF32) {
    out->append(reinterpret_cast<const char*>(v.data()), v.size() * 4);
  } else {
    std::vector<Eigen::half> half(v.size());
    for (size_t i = 0; i < half.size(); ++i) half[i] = Eigen::half(v[i]);
    out->append(reinterpret_cast<const char*>(half.data()), half.size() * 2);
  }
}

void ReadFeatures(const void* base, size_t off, int n, FeatureDtype dtype, float* out) {
  if (dtype == FeatureDtype::kF32) {
    std::memcpy(out, static_cast<const float*>(base) + off, size_t(n) * 4);
  } else {
    const auto* p = static_cast<const Eigen::half*>(base) + off;
    for (int i = 0; i < n; ++i) out[i] = float(p[i]);
  }
}

std::string ShardName(int i) { return absl::StrFormat("shard-%05d.bin", i); }
std::string MaskFileName(int i) { return absl::StrFormat("masks-%05d.bin", i); }

std::string EncodeMasks(const ShardData& s) {
  MaskHeader h{};
  std::memcpy(h.magic, kMaskMagic, 8);
  h.width = uint32_t(s.mask_width);
  h.height = uint32_t(s.mask_height);
  h.n = s.size();
  std::string out(reinterpret_cast<const char*>(&h), sizeof(h));
  out.append(reinterpret_cast<const char*>(s.masks.data()), s.masks.size() * 8);
  return out;
}

std::string EncodeShard(const ShardData& s, FeatureDtype dtype) {
  ShardHeader h{};
  std::memcpy(h.magic, kMagic, 8);
  h.version = kShardVersion;
  h.dtype = dtype == FeatureDtype::kF32 ? 0 : 1;
  h.n = s.size();
  h.dim = uint32_t(s.dim);
  h.patch_dim = uint32_t(s.patch_dim);
  std::string out(reinterpret_cast<const char*>(&h), sizeof(h));
  AppendFeatures(s.features, dtype, &out);
  AppendFeatures(s.patches, dtype, &out);
  out.append(reinterpret_cast<const char*>(s.states.data()), s.states.size() * 4);
  out.append(reinterpret_cast<const char*>(s.episode.data()), s.episode.size() * 4);
  out.append(reinterpret_cast<const char*>(s.frame.data()), s.frame.size() * 4);
  return out;
}

absl::Status CheckShardData(const ShardData& s, size_t num_episodes) {
  const size_t n = s.size();
  if (s.dim <= 0 || s.dim > kMaxDim || s.features.size() != n * size_t(s.dim) || s.patch_dim < 0 ||
      s.patch_dim > kMaxDim || s.patches.size() != n * size_t(s.patch_dim) ||
      s.states.size() != n * kStateDim || s.frame.size() != n) {
    return absl::InvalidArgumentError("shard arrays have inconsistent sizes");
  }
  if (s.mask_width != 0 || s.mask_height != 0 || !s.masks.empty()) {
    if (s.mask_width < 1 || s.mask_width > kMaxArmMaskSize || s.mask_height < 1 ||
        s.mask_height > kMaxArmMaskSize) {
      return absl::InvalidArgumentError(absl::StrCat("shard arm masks of ", s.mask_width, " x ",
                                                     s.mask_height, " are not within 1..",
                                                     kMaxArmMaskSize));
    }
    if (s.masks.size() != n * ArmMaskWords(s.mask_width, s.mask_height))
      return absl::InvalidArgumentError("shard arm masks do not match its entries");
  }
  for (uint32_t e : s.episode) {
    if (e >= num_episodes) return absl::InvalidArgumentError("shard refers to an unknown episode");
  }
  return absl::OkStatus();
}

json EpisodesJson(const std::vector<StoreEpisode>& eps) {
  json a = json::array();
  for (const auto& e : eps) a.push_back({e.id, e.task, e.embodiment});
  return a;
}

std::string Dump(const json& j) { return j.dump(1, ' ', false, json::error_handler_t::replace); }

absl::StatusOr<json> ReadJson(const std::string& path) {
  VICX_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::DataLossError(absl::StrCat("'", path, "' is not a valid JSON object"));
  }
  return j;
}

}  // namespace

const char* DtypeName(FeatureDtype d) { return d == FeatureDtype::kF32 ? "f32" : "f16"; }

absl::StatusOr<FeatureDtype> ParseDtype(const std::string& s) {
  if (s == "f32") return FeatureDtype::kF32;
  if (s == "f16") return FeatureDtype::kF16;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown feature dtype '", s, "' (known: f32, f16)"));
}

StateBounds PercentileBounds(const std::vector<float>& states) {
  StateBounds b;
  const size_t n = states.size() / kStateDim;
  for (int k = 0; k < kStateDim; ++k) {
    std::vector<float> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = states[i * kStateDim + k];
    if (n == 0) {
      b.lo[k] = -1;
      b.hi[k] = 1;
      continue;
    }
    std::sort(v.begin(), v.end());
    b.lo[k] = v[size_t(0.01 * double(n - 1))];
    b.hi[k] = v[size_t(0.99 * double(n - 1))];
    if (b.hi[k] - b.lo[k] < 1e-6f) b.hi[k] = b.lo[k] + 1e-6f;  // constant dimension
  }
  return b;
}

// ---------------------------------------------------------------------------------------------
// Writing

namespace {

json ManifestJson(const std::string& encoder_id, const ShardData& first, const StoreWriteOptions& o,
                  const StateBounds& b, const std::vector<StoreEpisode>& eps, const json& shards) {
  json man = {{"format", kStoreFormat},
              {"version", kStoreVersion},
              {"encoder", encoder_id},
              {"feature_dim", first.dim},
              {"patch_dim", first.patch_dim},
              {"feature_dtype", DtypeName(o.dtype)},
              {"arm_morph", o.arm_morph},
              {"state_dim", kStateDim},
              {"state_layout", {"hand_x_m", "hand_y_m", "hand_z_m", "gripper_open"}},
              {"state_bounds", {{"lo", b.lo}, {"hi", b.hi}, {"percentiles", {1, 99}}}},
              {"episodes", EpisodesJson(eps)},
              {"shards", shards}};
  if (first.mask_width > 0)
    man["arm_mask"] = {{"width", first.mask_width}, {"height", first.mask_height}};
  return man;
}

absl::StatusOr<json> WriteShardFile(const std::string& dir, int index, const ShardData& s,
                                    FeatureDtype dtype) {
  const std::string bytes = EncodeShard(s, dtype);
  const std::string name = ShardName(index);
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, name), bytes));
  json entry = {
      {"file", name}, {"entries", s.size()}, {"size", bytes.size()}, {"sha256", Sha256Hex(bytes)}};
  if (s.mask_width > 0) {
    const std::string masks = EncodeMasks(s);
    VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, MaskFileName(index)), masks));
    entry["masks"] = {
        {"file", MaskFileName(index)}, {"size", masks.size()}, {"sha256", Sha256Hex(masks)}};
  }
  return entry;
}

}  // namespace

absl::Status WriteStore(const std::string& dir, const std::string& encoder_id,
                        const std::vector<StoreEpisode>& episodes,
                        const std::vector<ShardData>& shards, const StoreWriteOptions& o) {
  if (shards.empty()) return absl::InvalidArgumentError("a store needs at least one shard");
  if (o.arm_morph < -16 || o.arm_morph > 16) {
    return absl::InvalidArgumentError(
        absl::StrCat("arm_morph ", o.arm_morph, " is not within -16..16"));
  }
  if (PathExists(dir))
    return absl::AlreadyExistsError(absl::StrCat("store '", dir, "' already exists"));
  const ShardData& first = shards[0];
  std::vector<float> all_states;
  for (const ShardData& s : shards) {
    VICX_RETURN_IF_ERROR(CheckShardData(s, episodes.size()));
    if (s.dim != first.dim || s.patch_dim != first.patch_dim)
      return absl::InvalidArgumentError("shards differ in feature or patch dimension");
    if (s.mask_width != first.mask_width || s.mask_height != first.mask_height)
      return absl::InvalidArgumentError("shards differ in their arm mask grid");
    all_states.insert(all_states.end(), s.states.begin(), s.states.end());
  }
  const std::string tmp = absl::StrCat(dir, ".tmp-", ::getpid());
  VICX_RETURN_IF_ERROR(RemoveAll(tmp));
  VICX_RETURN_IF_ERROR(MakeDirs(tmp));
  json list = json::array();
  for (size_t i = 0; i < shards.size(); ++i) {
    auto entry = WriteShardFile(tmp, int(i), shards[i], o.dtype);
    if (!entry.ok()) {
      (void)RemoveAll(tmp);
      return entry.status();
    }
    list.push_back(*entry);
  }
  const json man = ManifestJson(encoder_id, first, o, PercentileBounds(all_states), episodes, list);
  absl::Status st = WriteFileAtomic(JoinPath(tmp, "manifest.json"), Dump(man));
  if (st.ok()) st = RenameDir(tmp, dir);
  if (!st.ok()) (void)RemoveAll(tmp);
  return st;
}

absl::Status AppendShard(const std::string& dir, const std::vector<StoreEpisode>& new_episodes,
                         const ShardData& shard) {
  VICX_ASSIGN_OR_RETURN(auto store, ReferenceStore::Open(dir, /*verify_checksums=*/false));
  if (shard.dim != store->dim() || shard.patch_dim != store->patch_dim()) {
    return absl::InvalidArgumentError(absl::StrCat("new shard has feature/patch dims ", shard.dim,
                                                   "/", shard.patch_dim, ", the store has ",
                                                   store->dim(), "/", store->patch_dim()));
  }
  if (shard.mask_width != store->mask_width() || shard.mask_height != store->mask_height()) {
    return absl::InvalidArgumentError(
        absl::StrCat("new shard has arm masks of ", shard.mask_width, " x ", shard.mask_height,
                     ", the store ", store->mask_width(), " x ", store->mask_height()));
  }
  std::set<std::string> known;
  for (const auto& e : store->episodes()) known.insert(e.id);
  for (const auto& e : new_episodes) {
    if (!known.insert(e.id).second) {
      return absl::AlreadyExistsError(absl::StrCat("episode '", e.id, "' is already in the store"));
    }
  }
  std::vector<StoreEpisode> all = store->episodes();
  all.insert(all.end(), new_episodes.begin(), new_episodes.end());
  VICX_RETURN_IF_ERROR(CheckShardData(shard, all.size()));
  VICX_ASSIGN_OR_RETURN(json man, ReadJson(JoinPath(dir, "manifest.json")));
  const int index = store->num_shards();
  store.reset();
  // The new shard file is invisible until the manifest that lists it is renamed into place.
  VICX_ASSIGN_OR_RETURN(json entry,
                        WriteShardFile(dir, index, shard, *ParseDtype(man["feature_dtype"])));
  man["shards"].push_back(entry);
  man["episodes"] = EpisodesJson(all);
  return WriteFileAtomic(JoinPath(dir, "manifest.json"), Dump(man));
}

// ---------------------------------------------------------------------------------------------
// Reading

namespace {

// A read-only memory map of a whole file.
struct Mapping {
  void* map = MAP_FAILED;
  size_t size = 0;
  Mapping() = default;
  Mapping(const Mapping&) = delete;
  Mapping& operator=(const Mapping&) = delete;
  ~Mapping() {
    if (map != MAP_FAILED) ::munmap(map, size);
  }
  const char* data() const { return static_cast<const char*>(map); }
};

// Maps `path`, which must be `size` bytes (`what` names it in errors: "shard", "mask file").
absl::Status MapFile(const std::string& path, uint64_t size, const char* what, Mapping* m) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return absl::DataLossError(absl::StrCat(what, " '", path, "' is missing"));
  struct stat sb;
  if (::fstat(fd, &sb) != 0) {
    ::close(fd);
    return absl::DataLossError(absl::StrCat("cannot stat ", what, " '", path, "'"));
  }
  if (uint64_t(sb.st_size) != size) {
    ::close(fd);
    return absl::DataLossError(absl::StrCat(what, " '", path, "' is ", uint64_t(sb.st_size),
                                            " bytes, the manifest says ", size));
  }
  m->size = size;
  m->map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (m->map == MAP_FAILED) return absl::InternalError(absl::StrCat("cannot map '", path, "'"));
  return absl::OkStatus();
}

// The manifest's record of one file: {file, size, sha256}, the file named `name`.
absl::Status CheckFileEntry(const json& e, const std::string& name, const std::string& where) {
  if (!e.is_object() || !e.contains("file") || !e["file"].is_string() || !e.contains("size") ||
      !e["size"].is_number_unsigned() || !e.contains("sha256") || !e["sha256"].is_string()) {
    return absl::DataLossError(absl::StrCat(where, " needs file, size and sha256"));
  }
  if (e["file"] != name)
    return absl::DataLossError(absl::StrCat(where, ": file must be '", name, "'"));
  return absl::OkStatus();
}

}  // namespace

struct ReferenceStore::Shard {
  Mapping file, mask_file;
  uint64_t n = 0;
  const void* features = nullptr;
  const void* patches = nullptr;
  const float* states = nullptr;
  const uint32_t* episode = nullptr;
  const uint32_t* frame = nullptr;
  const uint64_t* masks = nullptr;  // null when the store keeps none
};

ReferenceStore::~ReferenceStore() = default;

int64_t ReferenceStore::shard_size(int s) const { return int64_t(shards_.at(size_t(s))->n); }

absl::StatusOr<std::unique_ptr<ReferenceStore>> ReferenceStore::Open(const std::string& dir,
                                                                     bool verify_checksums) {
  const std::string path = JoinPath(dir, "manifest.json");
  VICX_ASSIGN_OR_RETURN(const std::string manifest_text, ReadFile(path));
  json man = json::parse(manifest_text, nullptr, false);
  if (man.is_discarded() || !man.is_object()) {
    return absl::DataLossError(absl::StrCat("'", path, "' is not a valid JSON object"));
  }
  auto field = [&](const char* key) -> absl::StatusOr<const json*> {
    auto it = man.find(key);
    if (it == man.end())
      return absl::DataLossError(absl::StrCat(path, ": missing field '", key, "'"));
    return &*it;
  };
  auto bad = [&](const std::string& what) {
    return absl::DataLossError(absl::StrCat(path, ": ", what));
  };
  std::unique_ptr<ReferenceStore> st(new ReferenceStore());
  st->dir_ = dir;
  st->id_ = Sha256Hex(manifest_text).substr(0, 16);
  VICX_ASSIGN_OR_RETURN(const json* format, field("format"));
  if (!format->is_string() || *format != kStoreFormat)
    return bad("field 'format' is not 'vicx-store'");
  VICX_ASSIGN_OR_RETURN(const json* version, field("version"));
  if (!version->is_number_integer() || *version != kStoreVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat(path, ": store version ", version->dump(), " is not the supported version ",
                     kStoreVersion, "; rebuild it with `vicx index build`"));
  }
  VICX_ASSIGN_OR_RETURN(const json* enc, field("encoder"));
  if (!enc->is_string()) return bad("field 'encoder' is not a string");
  st->encoder_id_ = enc->get<std::string>();
  VICX_ASSIGN_OR_RETURN(const json* dim, field("feature_dim"));
  if (!dim->is_number_integer() || *dim < 1 || *dim > kMaxDim)
    return bad("field 'feature_dim' is out of range");
  st->dim_ = dim->get<int>();
  VICX_ASSIGN_OR_RETURN(const json* pdim, field("patch_dim"));
  if (!pdim->is_number_integer() || *pdim < 0 || *pdim > kMaxDim)
    return bad("field 'patch_dim' is out of range");
  st->patch_dim_ = pdim->get<int>();
  VICX_ASSIGN_OR_RETURN(const json* morph, field("arm_morph"));
  if (!morph->is_number_integer() || *morph < -16 || *morph > 16)
    return bad("field 'arm_morph' is not an integer within -16..16");
  st->arm_morph_ = morph->get<int>();
  if (auto it = man.find("arm_mask"); it != man.end()) {
    const json& m = *it;
    auto side = [&](const char* key) {
      return m.is_object() && m.contains(key) && m[key].is_number_integer() && m[key] >= 1 &&
             m[key] <= kMaxArmMaskSize;
    };
    if (!side("width") || !side("height")) {
      return bad(
          absl::StrCat("field 'arm_mask' needs width and height within 1..", kMaxArmMaskSize));
    }
    st->mask_width_ = m["width"].get<int>();
    st->mask_height_ = m["height"].get<int>();
  }
  VICX_ASSIGN_OR_RETURN(const json* dtype, field("feature_dtype"));
  if (!dtype->is_string()) return bad("field 'feature_dtype' is not a string");
  auto dt = ParseDtype(dtype->get<std::string>());
  if (!dt.ok()) return bad(std::string(dt.status().message()));
  st->dtype_ = *dt;
  VICX_ASSIGN_OR_RETURN(const json* sd, field("state_dim"));
  if (!sd->is_number_integer() || *sd != kStateDim) return bad("field 'state_dim' is not 4");
  VICX_ASSIGN_OR_RETURN(const json* bounds, field("state_bounds"));
  try {
    const auto lo = bounds->at("lo").get<std::vector<float>>();
    const auto hi = bounds->at("hi").get<std::vector<float>>();
    if (lo.size() != kStateDim || hi.size() != kStateDim)
      return bad("'state_bounds' must have 4 values each");
    for (int k = 0; k < kStateDim; ++k) {
      if (!(hi[k] > lo[k])) return bad("'state_bounds' hi must exceed lo");
      st->bounds_.lo[k] = lo[k];
      st->bounds_.hi[k] = hi[k];
    }
  } catch (const json::exception&) {
    return bad("field 'state_bounds' is malformed");
  }
  VICX_ASSIGN_OR_RETURN(const json* eps, field("episodes"));
  if (!eps->is_array()) return bad("field 'episodes' is not a list");
  for (const json& e : *eps) {
    if (!e.is_array() || e.size() != 3 || !e[0].is_string() || !e[1].is_string() ||
        !e[2].is_string()) {
      return bad("an 'episodes' entry is not [id, task, embodiment]");
    }
    st->episodes_.push_back(
        {e[0].get<std::string>(), e[1].get<std::string>(), e[2].get<std::string>()});
  }
  VICX_ASSIGN_OR_RETURN(const json* shards, field("shards"));
  if (!shards->is_array() || shards->empty()) return bad("field 'shards' is not a non-empty list");
  for (size_t i = 0; i < shards->size(); ++i) {
    const json& s = (*shards)[i];
    const std::string where = absl::StrCat("shards[", i, "]");
    const std::string file = ShardName(int(i));
    if (absl::Status fe = CheckFileEntry(s, file, where); !fe.ok())
      return bad(std::string(fe.message()));
    if (!s.contains("entries") || !s["entries"].is_number_unsigned())
      return bad(where + " needs entries");
    const uint64_t n = s["entries"], size = s["size"];
    if (n > (uint64_t{1} << 32) ||
        size != ShardBytes(n, uint32_t(st->dim_), uint32_t(st->patch_dim_), st->dtype_)) {
      return bad(absl::StrCat(where, ": size does not match entries and feature dim"));
    }
    const std::string fpath = JoinPath(dir, file);
    auto shard = std::make_unique<Shard>();
    VICX_RETURN_IF_ERROR(MapFile(fpath, size, "shard", &shard->file));
    const char* base = shard->file.data();
    ShardHeader h;
    std::memcpy(&h, base, sizeof(h));
    if (std::memcmp(h.magic, kMagic, 8) != 0 || h.version != kShardVersion || h.n != n ||
        h.dim != uint32_t(st->dim_) || h.patch_dim != uint32_t(st->patch_dim_) ||
        h.dtype != (st->dtype_ == FeatureDtype::kF32 ? 0u : 1u)) {
      return absl::DataLossError(
          absl::StrCat("shard '", fpath, "' header does not match the manifest"));
    }
    if (verify_checksums &&
        Sha256Hex(absl::string_view(base, size)) != s["sha256"].get<std::string>()) {
      return absl::DataLossError(absl::StrCat("shard '", fpath, "' fails its sha256 check"));
    }
    shard->n = n;
    size_t off = sizeof(ShardHeader);
    shard->features = base + off;
    off += n * st->dim_ * ElemSize(st->dtype_);
    shard->patches = base + off;
    off += n * st->patch_dim_ * ElemSize(st->dtype_);
    shard->states = reinterpret_cast<const float*>(base + off);
    off += n * kStateDim * 4;
    shard->episode = reinterpret_cast<const uint32_t*>(base + off);
    off += n * 4;
    shard->frame = reinterpret_cast<const uint32_t*>(base + off);
    for (uint64_t r = 0; r < n; ++r) {
      if (shard->episode[r] >= st->episodes_.size()) {
        return absl::DataLossError(
            absl::StrCat("shard '", fpath, "' row ", r, " names an unknown episode"));
      }
    }
    if (st->mask_width_ > 0) {
      if (!s.contains("masks")) return bad(where + ": the store keeps arm masks, this shard none");
      const std::string mwhere = where + ".masks";
      if (absl::Status fe = CheckFileEntry(s["masks"], MaskFileName(int(i)), mwhere); !fe.ok())
        return bad(std::string(fe.message()));
      const uint64_t msize = s["masks"]["size"];
      if (msize != MaskFileBytes(n, st->mask_width_, st->mask_height_))
        return bad(mwhere + ": size does not match entries and the arm mask grid");
      const std::string mpath = JoinPath(dir, MaskFileName(int(i)));
      VICX_RETURN_IF_ERROR(MapFile(mpath, msize, "mask file", &shard->mask_file));
      MaskHeader mh;
      std::memcpy(&mh, shard->mask_file.data(), sizeof(mh));
      if (std::memcmp(mh.magic, kMaskMagic, 8) != 0 || mh.n != n ||
          mh.width != uint32_t(st->mask_width_) || mh.height != uint32_t(st->mask_height_)) {
        return absl::DataLossError(
            absl::StrCat("mask file '", mpath, "' header does not match the manifest"));
      }
      if (verify_checksums && Sha256Hex(absl::string_view(shard->mask_file.data(), msize)) !=
                                  s["masks"]["sha256"].get<std::string>()) {
        return absl::DataLossError(absl::StrCat("mask file '", mpath, "' fails its sha256 check"));
      }
      shard->masks = reinterpret_cast<const uint64_t*>(shard->mask_file.data() + sizeof(mh));
    }
    st->total_ += int64_t(n);
    st->shards_.push_back(std::move(shard));
  }
  return st;
}

RobotState ReferenceStore::state(const Hit& h) const {
  const float* s = shards_[h.shard]->states + size_t(h.row) * kStateDim;
  return {s[0], s[1], s[2], s[3]};
}

const StoreEpisode& ReferenceStore::episode(const Hit& h) const {
  return episodes_[shards_[h.shard]->episode[h.row]];
}

uint32_t ReferenceStore::frame(const Hit& h) const { return shards_[h.shard]->frame[h.row]; }

void ReferenceStore::feature(const Hit& h, float* out) const {
  ReadFeatures(shards_[h.shard]->features, size_t(h.row) * dim_, dim_, dtype_, out);
}

void ReferenceStore::patches(const Hit& h, float* out) const {
  ReadFeatures(shards_[h.shard]->patches, size_t(h.row) * patch_dim_, patch_dim_, dtype_, out);
}

void ReferenceStore::image_vector(const Hit& h, float* out) const {
  patches(h, out);
  feature(h, out + patch_dim_);
}

absl::Span<const uint64_t> ReferenceStore::mask(const Hit& h) const {
  const Shard& s = *shards_[h.shard];
  if (s.masks == nullptr) return {};
  const size_t words = ArmMaskWords(mask_width_, mask_height_);
  return absl::MakeConstSpan(s.masks + size_t(h.row) * words, words);
}

uint32_t ReferenceStore::episode_index(const Hit& h) const {
  return shards_[h.shard]->episode[h.row];
}

std::vector<uint8_t> ReferenceStore::Allowed(int shard, const SearchFilter& f) const {
  // Decide per episode once, then per row by its episode index.
  std::vector<uint8_t> ep_ok(episodes_.size(), 1);
  const std::set<std::string> excl(f.exclude_episodes.begin(), f.exclude_episodes.end());
  const std::set<std::string> tasks(f.tasks.begin(), f.tasks.end());
  const std::set<std::string> embs(f.embodiments.begin(), f.embodiments.end());
  for (size_t e = 0; e < episodes_.size(); ++e) {
    const StoreEpisode& ep = episodes_[e];
    ep_ok[e] = !excl.count(ep.id) && (tasks.empty() || tasks.count(ep.task)) &&
               (embs.empty() || embs.count(ep.embodiment));
  }
  const Shard& s = *shards_[size_t(shard)];
  std::vector<uint8_t> ok(s.n);
  for (uint64_t r = 0; r < s.n; ++r) ok[r] = ep_ok[s.episode[r]];
  return ok;
}

absl::Status ReferenceStore::Search(const float* queries, int nq, int k, const SearchFilter& filter,
                                    std::vector<std::vector<Hit>>* out, int threads) const {
  if (nq < 0 || k < 0) return absl::InvalidArgumentError("Search: nq and k must be >= 0");
  if (k > 1024) return absl::InvalidArgumentError("Search: k must be <= 1024");
  out->assign(size_t(nq), {});
  if (nq == 0 || k == 0) return absl::OkStatus();
  const bool filtered =
      !filter.exclude_episodes.empty() || !filter.tasks.empty() || !filter.embodiments.empty();
  // The queries packed once as a linear layer's weights; each block of store rows is then one
  // kernel call that reads the rows where they lie (see core/linalg/kernels.h). A row's score
  // for a query is one fixed-order dot product, whatever else is in the batch, but it still
  // differs in its last bits from the double-precision one below: so the kernel only
  // shortlists k + kMargin candidates, and the shortlist is re-scored in double precision and
  // ranked on that.
  const linalg::PackedLinear packed = linalg::PackLinear(queries, dim_, nullptr, nq, dim_);
  constexpr int kMargin = 8;
  const int kc = k + kMargin;
  // Per shard, per query: the best kc as (score, row), found by blocked scoring + partial top-k.
  struct Cand {
    float score;
    uint32_t shard, row;
  };
  // The one order of candidates, within a shard, across shards and in the result: higher
  // score, then the lower (shard, row). Rows are scanned in increasing order, so a later row
  // never displaces an equal score.
  auto better = [](const Cand& a, const Cand& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.shard != b.shard ? a.shard < b.shard : a.row < b.row;
  };
  std::vector<std::vector<std::vector<Cand>>> per_shard(shards_.size());
  auto search_shard = [&](size_t si) {
    const Shard& s = *shards_[si];
    std::vector<uint8_t> allowed;
    if (filtered) allowed = Allowed(int(si), filter);
    constexpr uint64_t kBlock = 1024;
    std::vector<float> block_f32;
    std::vector<float> scores(kBlock * size_t(nq));  // [block x nq], row-major: a row's scores
    // Per query, candidates above `floor` (the kc-th best kept so far) are appended, and a
    // buffer of 2 kc is cut back to the best kc. That keeps exactly the set a heap of kc would,
    // at one comparison per row: at k = 200 (re-ranking) heap updates were most of the search.
    std::vector<std::vector<Cand>> best(static_cast<size_t>(nq));
    std::vector<float> floor(static_cast<size_t>(nq), -std::numeric_limits<float>::infinity());
    auto cut = [&](int qi) {
      auto& b = best[size_t(qi)];
      std::nth_element(b.begin(), b.begin() + (kc - 1), b.end(), better);
      b.resize(size_t(kc));
      floor[size_t(qi)] = b[size_t(kc - 1)].score;  // the worst kept: all before are better
    };
    for (auto& b : best) b.reserve(size_t(2 * kc));
    for (uint64_t r0 = 0; r0 < s.n; r0 += kBlock) {
      const uint64_t nb = std::min(kBlock, s.n - r0);
      const float* rows = nullptr;
      if (dtype_ == FeatureDtype::kF32) {
        rows = static_cast<const float*>(s.features) + r0 * dim_;
      } else {
        const auto* h = static_cast<const Eigen::half*>(s.features) + r0 * dim_;
        block_f32.resize(nb * dim_);
        for (uint64_t i = 0; i < nb * dim_; ++i) block_f32[i] = float(h[i]);
        rows = block_f32.data();
      }
      linalg::ApplyLinear(packed, rows, int(nb), dim_, scores.data(), nq,
                          linalg::LinearMode::kStore);
      for (uint64_t j = 0; j < nb; ++j) {
        const uint32_t row = uint32_t(r0 + j);
        if (filtered && !allowed[row]) continue;
        const float* row_scores = scores.data() + j * size_t(nq);
        for (int qi = 0; qi < nq; ++qi) {
          // Written as !(>) so that a NaN score (a corrupt row or query) is never kept: it
          // would break the ordering nth_element relies on.
          if (!(row_scores[qi] > floor[size_t(qi)])) continue;
          auto& b = best[size_t(qi)];
          b.push_back({row_scores[qi], uint32_t(si), row});
          if (int(b.size()) == 2 * kc) cut(qi);
        }
      }
    }
    for (int qi = 0; qi < nq; ++qi) {
      if (int(best[size_t(qi)].size()) > kc) cut(qi);
    }
    per_shard[si] = std::move(best);
  };
  const int nthreads = std::max(1, std::min<int>(threads, int(shards_.size())));
  if (nthreads == 1) {
    for (size_t si = 0; si < shards_.size(); ++si) search_shard(si);
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < nthreads; ++t) {
      pool.emplace_back([&, t] {
        for (size_t si = size_t(t); si < shards_.size(); si += size_t(nthreads)) search_shard(si);
      });
    }
    for (auto& th : pool) th.join();
  }
  std::vector<float> feat(static_cast<size_t>(dim_));
  for (int qi = 0; qi < nq; ++qi) {
    std::vector<Cand> all;
    for (const auto& shard_best : per_shard)
      all.insert(all.end(), shard_best[size_t(qi)].begin(), shard_best[size_t(qi)].end());
    // Across shards too, only the best kc by the GEMM's scores can be among the best k.
    if (int(all.size()) > kc) {
      std::nth_element(all.begin(), all.begin() + (kc - 1), all.end(), better);
      all.resize(size_t(kc));
    }
    const float* qv = queries + ptrdiff_t(qi) * dim_;
    for (Cand& c : all) {
      feature(Hit{c.shard, c.row, 0.f}, feat.data());
      double dot = 0;
      for (int d = 0; d < dim_; ++d) dot += double(qv[d]) * double(feat[size_t(d)]);
      c.score = float(dot);
    }
    std::sort(all.begin(), all.end(), better);
    if (int(all.size()) > k) all.resize(size_t(k));
    auto& hits = (*out)[size_t(qi)];
    for (const Cand& c : all) hits.push_back({c.shard, c.row, c.score});
  }
  return absl::OkStatus();
}

}  // namespace vicx
