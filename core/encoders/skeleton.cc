// "skeleton": where the arm's centre lines are, on a coarse blurred grid.
//
// The silhouette encoder is faithful to pose for the arm it was built on, but a boxier, thicker
// arm covers more cells and its features drift away from the red arm's. Thinning the mask to
// one-pixel centre lines first removes link thickness, so what remains is the kinematic layout
// (link directions and joint positions) that both embodiments share.
//   global:  skeleton of the 112 x 112 mask, pixel count per 16 x 16 cell, Gaussian blur sigma 1
//            cell, centred, L2-normalised (256-D)
//   patches: 16 x 16 grid, per cell [skeleton density, mask coverage] (2-D)
#include "absl/strings/str_format.h"
#include "core/encoders/encoder.h"
#include "core/encoders/pixel_grids.h"
#include "core/encoders/registry.h"

namespace vicx::encoders {
namespace {

constexpr int kSize = 112, kGrid = 16;
constexpr float kSigma = 1.0f;

class Skeleton : public ImageEncoder {
 public:
  Skeleton()
      : id_{"skeleton", 1,
            absl::StrFormat("size=%d,grid=%d,sigma=%.2f,threshold=%d", kSize, kGrid, kSigma,
                            kMaskThreshold),
            ""} {}
  const EncoderId& id() const override { return id_; }
  int global_dim() const override { return kGrid * kGrid; }
  int grid_h() const override { return kGrid; }
  int grid_w() const override { return kGrid; }
  int patch_dim() const override { return 2; }

  absl::Status Encode(const Image& img, ImageFeatures* out) const override {
    VICX_RETURN_IF_ERROR(CheckInput(img));
    const std::vector<float> cov = MaskCoverage(img, kSize, kSize);
    std::vector<uint8_t> bin(cov.size());
    for (size_t i = 0; i < cov.size(); ++i) bin[i] = cov[i] >= 0.5f;
    const std::vector<uint8_t> skel = Thin(std::move(bin), kSize, kSize);
    constexpr int kCell = kSize / kGrid;
    std::vector<float> grid(size_t(kGrid) * kGrid, 0.f);
    for (int y = 0; y < kSize; ++y) {
      for (int x = 0; x < kSize; ++x)
        grid[size_t(y / kCell) * kGrid + x / kCell] += skel[size_t(y) * kSize + x];
    }
    for (float& g : grid) g /= float(kCell);  // about 1 per cell crossed by a centre line
    out->global = Blur(grid, kGrid, kGrid, kSigma);
    CenterAndNormalize(&out->global, 0, out->global.size());
    const std::vector<float> coarse = MaskCoverage(img, kGrid, kGrid);
    out->grid_h = out->grid_w = kGrid;
    out->patch_dim = 2;
    out->patches.resize(size_t(kGrid) * kGrid * 2);
    for (size_t c = 0; c < grid.size(); ++c) {
      out->patches[2 * c] = grid[c];
      out->patches[2 * c + 1] = coarse[c];
    }
    return absl::OkStatus();
  }

 private:
  EncoderId id_;
};

}  // namespace

std::unique_ptr<ImageEncoder> MakeSkeleton() { return std::make_unique<Skeleton>(); }

}  // namespace vicx::encoders
