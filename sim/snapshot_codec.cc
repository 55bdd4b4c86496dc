#include "sim/snapshot_codec.h"

#include <array>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace vicx::sim {
namespace {

constexpr char kMagic[4] = {'V', 'X', 'S', 'N'};
constexpr uint32_t kVersion = 1;
// Far above any scene's state size; bounds what a malformed count can make us allocate.
constexpr uint32_t kMaxArray = 1 << 20;

template <typename T>
void Put(std::string* out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out->append(b, sizeof(T));
}

class Reader {
 public:
  explicit Reader(absl::string_view b) : b_(b) {}
  template <typename T>
  bool Get(T* v) {
    if (b_.size() < sizeof(T)) return false;
    std::memcpy(v, b_.data(), sizeof(T));
    b_.remove_prefix(sizeof(T));
    return true;
  }
  bool GetArray(std::vector<double>* v) {
    uint32_t n = 0;
    if (!Get(&n) || n > kMaxArray || b_.size() < size_t(n) * sizeof(double)) return false;
    v->resize(n);
    if (n > 0) std::memcpy(v->data(), b_.data(), size_t(n) * sizeof(double));
    b_.remove_prefix(size_t(n) * sizeof(double));
    return true;
  }
  size_t left() const { return b_.size(); }

 private:
  absl::string_view b_;
};

template <typename S>
auto Arrays(S& s) {
  return std::array{&s.qpos,      &s.qvel,       &s.act,      &s.ctrl,     &s.qacc_warmstart,
                    &s.mocap_pos, &s.mocap_quat, &s.body_pos, &s.site_pos, &s.task_params};
}

}  // namespace

std::string EncodeSnapshot(const Snapshot& s) {
  std::string out(kMagic, sizeof(kMagic));
  Put(&out, kVersion);
  Put(&out, s.time);
  Put(&out, int32_t(s.step));
  Put(&out, uint64_t(s.seed));
  Put(&out, uint8_t(s.succeeded ? 1 : 0));
  Put(&out, int32_t(s.success_step));
  for (const std::vector<double>* v : Arrays(s)) {
    Put(&out, uint32_t(v->size()));
    out.append(reinterpret_cast<const char*>(v->data()), v->size() * sizeof(double));
  }
  return out;
}

absl::StatusOr<Snapshot> DecodeSnapshot(absl::string_view bytes) {
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 4) != 0) {
    return absl::InvalidArgumentError("snapshot: not an encoded snapshot (bad magic)");
  }
  Reader r(bytes.substr(4));
  uint32_t version = 0;
  r.Get(&version);
  if (version != kVersion) {
    return absl::InvalidArgumentError(absl::StrCat("snapshot: unsupported version ", version));
  }
  Snapshot s;
  int32_t step = 0, success_step = 0;
  uint64_t seed = 0;
  uint8_t succeeded = 0;
  bool ok =
      r.Get(&s.time) && r.Get(&step) && r.Get(&seed) && r.Get(&succeeded) && r.Get(&success_step);
  for (std::vector<double>* v : Arrays(s)) ok = ok && r.GetArray(v);
  if (!ok) return absl::InvalidArgumentError("snapshot: truncated or an array count is too large");
  if (r.left() != 0) {
    return absl::InvalidArgumentError(absl::StrCat("snapshot: ", r.left(), " trailing bytes"));
  }
  if (succeeded > 1 || step < 0) {
    return absl::InvalidArgumentError("snapshot: bad step or success flag");
  }
  s.step = step;
  s.seed = seed;
  s.succeeded = succeeded == 1;
  s.success_step = success_step;
  return s;
}

}  // namespace vicx::sim
