// "silhouette": the robot mask's coverage on a coarse grid, blurred.
//
// With a fixed camera, where the arm's pixels are *is* its pose; a coverage grid blurred by
// about one cell turns "a little shifted" into "a little less similar", which is what makes
// nearest neighbours in feature space nearest in robot state. The mask ignores colour and
// texture, so an orange boxy arm retrieves red-arm references by shape alone.
//   global:  16 x 16 coverage, Gaussian blur sigma 1 cell, centred, L2-normalised (256-D)
//   patches: 16 x 16 grid, per cell the 2 x 2 sub-cell coverages of a 32 x 32 grid (4-D)
// "silhouette-mask" is the same computation fed the frame's robot mask (reads_mask): every arm
// pixel counts, the dark ones too, which the arm-only frame's brightness loses (about a third
// of the canonical arm's, at its black joints). Its own id keeps its stores and models apart.
#include "absl/strings/str_format.h"
#include "core/encoders/encoder.h"
#include "core/encoders/pixel_grids.h"
#include "core/encoders/registry.h"

namespace vicx::encoders {
namespace {

constexpr int kGrid = 16;
constexpr float kSigma = 1.0f;

class Silhouette : public ImageEncoder {
 public:
  explicit Silhouette(bool reads_mask)
      : id_{reads_mask ? "silhouette-mask" : "silhouette", 1,
            absl::StrFormat("grid=%d,sigma=%.2f,threshold=%d", kGrid, kSigma, kMaskThreshold), ""},
        reads_mask_(reads_mask) {}
  const EncoderId& id() const override { return id_; }
  bool reads_mask() const override { return reads_mask_; }
  int global_dim() const override { return kGrid * kGrid; }
  int grid_h() const override { return kGrid; }
  int grid_w() const override { return kGrid; }
  int patch_dim() const override { return 4; }

  absl::Status Encode(const Image& img, ImageFeatures* out) const override {
    VICX_RETURN_IF_ERROR(CheckInput(img));
    out->global = Blur(MaskCoverage(img, kGrid, kGrid), kGrid, kGrid, kSigma);
    CenterAndNormalize(&out->global, 0, out->global.size());
    const std::vector<float> fine = MaskCoverage(img, 2 * kGrid, 2 * kGrid);
    out->grid_h = out->grid_w = kGrid;
    out->patch_dim = 4;
    out->patches.resize(size_t(kGrid) * kGrid * 4);
    for (int y = 0; y < kGrid; ++y) {
      for (int x = 0; x < kGrid; ++x) {
        float* p = &out->patches[(size_t(y) * kGrid + x) * 4];
        for (int k = 0; k < 4; ++k) p[k] = fine[size_t(2 * y + k / 2) * 2 * kGrid + 2 * x + k % 2];
      }
    }
    return absl::OkStatus();
  }

 private:
  EncoderId id_;
  bool reads_mask_;
};

}  // namespace

std::unique_ptr<ImageEncoder> MakeSilhouette() { return std::make_unique<Silhouette>(false); }
std::unique_ptr<ImageEncoder> MakeSilhouetteMask() { return std::make_unique<Silhouette>(true); }

}  // namespace vicx::encoders
