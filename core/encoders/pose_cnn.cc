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
#include "core/linalg/conv2d.h"

namespace vicx {
namespace {

constexpr float kSigma = 1.0f;  // the silhouette's blur, in cells of the 16 x 16 grid

// Each layer is a convolution of core/linalg on pixel-major maps, shaped as the header's table.
linalg::Conv2d MakeLayer(const PoseCnnConv& c, const float* w, const float* b) {
  return linalg::PackConv2d({c.in, c.out, c.kernel, c.stride}, w, b);
}

class PoseCnn : public ImageEncoder {
 public:
  PoseCnn(std::vector<linalg::Conv2d> down, linalg::Conv2d up, linalg::Conv2d head, std::string sha)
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
    for (const linalg::Conv2d& l : down_) {
      linalg::ApplyConv2d(l, /*relu=*/true, a, h, w, &b, &h, &w, &cols);
      a.swap(b);
    }
    a = linalg::Upsample2Nearest(a, h, w, up_.shape.in);
    h *= 2;
    w *= 2;
    linalg::ApplyConv2d(up_, /*relu=*/true, a, h, w, &b, &h, &w, &cols);
    linalg::ApplyConv2d(head_, /*relu=*/false, b, h, w, &a, &h, &w, &cols);
    for (float& v : a) v = 1.f / (1.f + std::exp(-v));
    PoseCnnFeatures(a, out);
    return absl::OkStatus();
  }

 private:
  EncoderId id_;
  std::vector<linalg::Conv2d> down_;
  linalg::Conv2d up_, head_;
};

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
  TensorTable table(tensors, weights_path, "pose-cnn");
  auto layer = [&](const PoseCnnConv& c) -> absl::StatusOr<linalg::Conv2d> {
    const std::string n = c.name;
    VICX_ASSIGN_OR_RETURN(const NamedTensor* w,
                          table.Take(n + ".weight", {c.out, c.in, c.kernel, c.kernel}));
    VICX_ASSIGN_OR_RETURN(const NamedTensor* b, table.Take(n + ".bias", {c.out}));
    return MakeLayer(c, w->data.data(), b->data.data());
  };
  std::vector<linalg::Conv2d> down;
  for (const PoseCnnConv& c : kPoseCnnDown) {
    VICX_ASSIGN_OR_RETURN(linalg::Conv2d l, layer(c));
    down.push_back(std::move(l));
  }
  VICX_ASSIGN_OR_RETURN(linalg::Conv2d up, layer(kPoseCnnUp));
  VICX_ASSIGN_OR_RETURN(linalg::Conv2d head, layer(kPoseCnnHead));
  VICX_RETURN_IF_ERROR(table.CheckAllTaken());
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
