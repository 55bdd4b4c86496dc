#include "core/encoders/pose_cnn.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/encoders/pixel_grids.h"
#include "core/encoders/registry.h"
#include "core/linalg/kernels.h"

namespace vicx {
namespace {

constexpr float kSigma = 1.0f;  // the silhouette's blur, in cells of the 16 x 16 grid

// Activations are pixel-major [h, w, c], so that one output pixel's receptive field is k rows
// of k * c contiguous floats, and a convolution is im2col into one row per output pixel and a
// linear layer over those rows: the packed kernels of core/linalg, the weights packed once.
struct Layer {
  PoseCnnConv spec;
  linalg::PackedLinear packed;  // [out, k * k * in], columns ordered (ky, kx, ci)
};

// torch's [out, in, k, k] weights reordered to the (ky, kx, ci) columns of our im2col, packed.
Layer MakeLayer(const PoseCnnConv& c, const float* w, const float* b) {
  const int k = c.kernel, cols = c.in * k * k;
  std::vector<float> reordered(size_t(c.out) * cols);
  for (int o = 0; o < c.out; ++o)
    for (int ci = 0; ci < c.in; ++ci)
      for (int ky = 0; ky < k; ++ky)
        for (int kx = 0; kx < k; ++kx) {
          reordered[size_t(o) * cols + size_t((ky * k + kx) * c.in + ci)] =
              w[((size_t(o) * c.in + ci) * k + ky) * k + kx];
        }
  return Layer{c, linalg::PackLinear(reordered.data(), cols, b, c.out, cols)};
}

// One convolution (zero padding k / 2) of a [h, w, in] map into [oh, ow, out].
void Conv(const Layer& l, bool relu, const std::vector<float>& in, int h, int w,
          std::vector<float>* out, int* out_h, int* out_w, std::vector<float>* cols) {
  const int k = l.spec.kernel, s = l.spec.stride, pad = k / 2, c = l.spec.in;
  const int oh = (h + 2 * pad - k) / s + 1, ow = (w + 2 * pad - k) / s + 1;
  const int row = c * k * k, n = oh * ow;
  cols->assign(size_t(n) * row, 0.f);
  for (int oy = 0; oy < oh; ++oy) {
    for (int ox = 0; ox < ow; ++ox) {
      float* dst = &(*cols)[size_t(oy * ow + ox) * row];
      for (int ky = 0; ky < k; ++ky) {
        const int iy = oy * s + ky - pad;
        if (iy < 0 || iy >= h) continue;
        for (int kx = 0; kx < k; ++kx) {
          const int ix = ox * s + kx - pad;
          if (ix < 0 || ix >= w) continue;
          std::copy_n(&in[(size_t(iy) * w + ix) * c], c, dst + (ky * k + kx) * c);
        }
      }
    }
  }
  out->resize(size_t(n) * l.spec.out);
  linalg::ApplyLinear(l.packed, cols->data(), n, row, out->data(), l.spec.out,
                      linalg::LinearMode::kStore);
  if (relu) {
    for (float& v : *out) v = std::max(v, 0.f);
  }
  *out_h = oh;
  *out_w = ow;
}

// Nearest-neighbour upsampling x2 of a [h, w, c] map.
std::vector<float> Upsample2(const std::vector<float>& in, int c, int h, int w) {
  std::vector<float> out(size_t(c) * 4 * h * w);
  for (int y = 0; y < 2 * h; ++y)
    for (int x = 0; x < 2 * w; ++x)
      std::copy_n(&in[(size_t(y / 2) * w + x / 2) * c], c, &out[(size_t(y) * 2 * w + x) * c]);
  return out;
}

class PoseCnn : public ImageEncoder {
 public:
  PoseCnn(std::vector<Layer> down, Layer up, Layer head, std::string sha)
      : id_{kPoseCnnName, 1,
            absl::StrFormat("input=%d,output=%d,grid=%d,sigma=%.2f,threshold=%d", kPoseCnnInput,
                            kPoseCnnOutput, kPoseCnnGrid, kSigma, encoders::kMaskThreshold),
            std::move(sha)},
        down_(std::move(down)),
        up_(std::move(up)),
        head_(std::move(head)) {}

  const EncoderId& id() const override { return id_; }
  bool reads_mask() const override { return true; }
  int global_dim() const override { return kPoseCnnGrid * kPoseCnnGrid; }
  int grid_h() const override { return kPoseCnnGrid; }
  int grid_w() const override { return kPoseCnnGrid; }
  int patch_dim() const override { return 4; }

  absl::Status Encode(const Image& img, ImageFeatures* out) const override {
    VICX_RETURN_IF_ERROR(encoders::CheckInput(img));
    std::vector<float> a = PoseCnnInput(img), b, cols;
    int h = kPoseCnnInput, w = kPoseCnnInput;
    for (const Layer& l : down_) {
      Conv(l, /*relu=*/true, a, h, w, &b, &h, &w, &cols);
      a.swap(b);
    }
    a = Upsample2(a, up_.spec.in, h, w);
    h *= 2;
    w *= 2;
    Conv(up_, /*relu=*/true, a, h, w, &b, &h, &w, &cols);
    Conv(head_, /*relu=*/false, b, h, w, &a, &h, &w, &cols);
    for (float& v : a) v = 1.f / (1.f + std::exp(-v));
    PoseCnnFeatures(a, out);
    return absl::OkStatus();
  }

 private:
  EncoderId id_;
  std::vector<Layer> down_;
  Layer up_, head_;
};

// The tensor `name` with exactly `shape`, or an error naming the file, the tensor and both shapes.
absl::StatusOr<const NamedTensor*> Expect(const std::map<std::string, const NamedTensor*>& byname,
                                          const std::string& name,
                                          const std::vector<int64_t>& shape,
                                          const std::string& path) {
  auto it = byname.find(name);
  if (it == byname.end()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": tensor '", name, "' is missing (not a pose-cnn weights file?)"));
  }
  if (it->second->shape != shape) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": tensor '", name, "' has shape [", absl::StrJoin(it->second->shape, ", "),
        "], expected [", absl::StrJoin(shape, ", "), "]"));
  }
  for (float v : it->second->data) {
    if (!std::isfinite(v))
      return absl::InvalidArgumentError(absl::StrCat(path, ": tensor '", name, "' is not finite"));
  }
  return it->second;
}

}  // namespace

std::vector<float> PoseCnnInput(const Image& mask) {
  return encoders::MaskCoverage(mask, kPoseCnnInput, kPoseCnnInput);
}

std::vector<float> PoseCnnTarget(const Image& canonical_arm_only) {
  return encoders::MaskCoverage(canonical_arm_only, kPoseCnnOutput, kPoseCnnOutput);
}

void PoseCnnFeatures(const std::vector<float>& fine, ImageFeatures* out) {
  constexpr int g = kPoseCnnGrid, f = kPoseCnnOutput;
  static_assert(f == 2 * g, "each feature cell holds 2 x 2 output cells");
  std::vector<float> coarse(size_t(g) * g);
  out->grid_h = out->grid_w = g;
  out->patch_dim = 4;
  out->patches.resize(size_t(g) * g * 4);
  for (int y = 0; y < g; ++y) {
    for (int x = 0; x < g; ++x) {
      float* p = &out->patches[(size_t(y) * g + x) * 4];
      float sum = 0;
      for (int k = 0; k < 4; ++k) sum += p[k] = fine[size_t(2 * y + k / 2) * f + 2 * x + k % 2];
      coarse[size_t(y) * g + x] = sum / 4;
    }
  }
  out->global = encoders::Blur(coarse, g, g, kSigma);
  encoders::CenterAndNormalize(&out->global, 0, out->global.size());
}

absl::StatusOr<std::unique_ptr<ImageEncoder>> MakePoseCnnEncoder(const std::string& weights_path) {
  VICX_ASSIGN_OR_RETURN(std::string bytes, ReadFile(weights_path));
  return PoseCnnEncoderFromBytes(bytes, weights_path);
}

absl::StatusOr<std::unique_ptr<ImageEncoder>> PoseCnnEncoderFromBytes(
    const std::string& bytes, const std::string& weights_path) {
  VICX_ASSIGN_OR_RETURN(std::vector<NamedTensor> tensors, DecodeSafetensors(bytes, weights_path));
  std::map<std::string, const NamedTensor*> byname;
  for (const NamedTensor& t : tensors) byname[t.name] = &t;
  auto layer = [&](const PoseCnnConv& c) -> absl::StatusOr<Layer> {
    const std::string n = c.name;
    VICX_ASSIGN_OR_RETURN(
        const NamedTensor* w,
        Expect(byname, n + ".weight", {c.out, c.in, c.kernel, c.kernel}, weights_path));
    VICX_ASSIGN_OR_RETURN(const NamedTensor* b, Expect(byname, n + ".bias", {c.out}, weights_path));
    byname.erase(n + ".weight");
    byname.erase(n + ".bias");
    return MakeLayer(c, w->data.data(), b->data.data());
  };
  std::vector<Layer> down;
  for (const PoseCnnConv& c : kPoseCnnDown) {
    VICX_ASSIGN_OR_RETURN(Layer l, layer(c));
    down.push_back(std::move(l));
  }
  VICX_ASSIGN_OR_RETURN(Layer up, layer(kPoseCnnUp));
  VICX_ASSIGN_OR_RETURN(Layer head, layer(kPoseCnnHead));
  if (!byname.empty()) {
    std::vector<std::string> extra;
    for (const auto& [name, t] : byname) extra.push_back(name);
    return absl::InvalidArgumentError(
        absl::StrCat(weights_path, ": unexpected tensors ", absl::StrJoin(extra, ", ")));
  }
  return std::unique_ptr<ImageEncoder>(
      new PoseCnn(std::move(down), std::move(up), std::move(head), Sha256Hex(bytes)));
}

std::vector<std::string> LearnedEncoderDirs() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("VICX_ENCODER_PATH")) {
    for (absl::string_view d : absl::StrSplit(env, ':', absl::SkipEmpty())) dirs.emplace_back(d);
  }
  dirs.push_back("models");
  return dirs;
}

absl::StatusOr<std::string> FindLearnedEncoder(const std::string& name, const std::string& sha256) {
  std::vector<std::string> tried;
  for (const std::string& d : LearnedEncoderDirs()) {
    const std::string path = JoinPath(JoinPath(d, name), "encoder.safetensors");
    tried.push_back(path);
    if (!PathExists(path)) continue;
    if (sha256.empty()) return path;
    auto sha = Sha256File(path);
    if (sha.ok() && *sha == sha256) return path;
    tried.back() += " (other weights)";
  }
  return absl::NotFoundError(absl::StrCat(
      "encoder '", name, "'", sha256.empty() ? "" : absl::StrCat(" with weights sha256 ", sha256),
      " not found; searched ", absl::StrJoin(tried, ", "),
      " (VICX_ENCODER_PATH adds directories, each holding NAME/encoder.safetensors)"));
}

}  // namespace vicx
