// "hog": histograms of oriented gradients of the arm-only frame on an 8 x 8 cell grid.
//
// Edges carry the arm's link directions, which a coverage grid blurs away. Gradients are taken
// on the robot mask (not on colours), so the encoder stays blind to paint and lighting, as the
// cross-embodiment case needs: source=mask. Each cell's 9-bin unsigned orientation histogram
// (magnitude-weighted, on a 112 x 112 resampling) is the patch feature; the global feature is
// all cells concatenated, centred and L2-normalised (576-D).
#include <cmath>

#include "absl/strings/str_format.h"
#include "core/encoders/encoder.h"
#include "core/encoders/pixel_grids.h"
#include "core/encoders/registry.h"

namespace vicx::encoders {
namespace {

constexpr int kSize = 112, kCells = 8, kBins = 9;

class Hog : public ImageEncoder {
 public:
  Hog()
      : id_{"hog", 1,
            absl::StrFormat("size=%d,cells=%d,bins=%d,source=mask,threshold=%d", kSize, kCells,
                            kBins, kMaskThreshold),
            ""} {}
  const EncoderId& id() const override { return id_; }
  int global_dim() const override { return kCells * kCells * kBins; }
  int grid_h() const override { return kCells; }
  int grid_w() const override { return kCells; }
  int patch_dim() const override { return kBins; }

  absl::Status Encode(const Image& img, ImageFeatures* out) const override {
    VICX_RETURN_IF_ERROR(CheckInput(img));
    // A slightly blurred mask gives smooth gradients along the silhouette's boundary.
    const std::vector<float> m = Blur(MaskCoverage(img, kSize, kSize), kSize, kSize, 1.0f);
    std::vector<float> hist(size_t(kCells) * kCells * kBins, 0.f);
    const int cell = kSize / kCells;
    for (int y = 1; y < kSize - 1; ++y) {
      for (int x = 1; x < kSize - 1; ++x) {
        const float gx = m[size_t(y) * kSize + x + 1] - m[size_t(y) * kSize + x - 1];
        const float gy = m[size_t(y + 1) * kSize + x] - m[size_t(y - 1) * kSize + x];
        const float mag = std::sqrt(gx * gx + gy * gy);
        if (mag < 1e-4f) continue;
        float a = std::atan2(gy, gx);
        if (a < 0) a += float(M_PI);                     // unsigned orientation
        const float b = a / float(M_PI) * kBins - 0.5f;  // soft-assign to the two nearest bins
        const int b0 = int(std::floor(b));
        const float w1 = b - b0;
        const size_t base = (size_t(y / cell) * kCells + x / cell) * kBins;
        hist[base + (b0 + kBins) % kBins] += mag * (1 - w1);
        hist[base + (b0 + 1) % kBins] += mag * w1;
      }
    }
    out->grid_h = out->grid_w = kCells;
    out->patch_dim = kBins;
    out->patches = hist;
    out->global = hist;
    CenterAndNormalize(&out->global, 0, out->global.size());
    return absl::OkStatus();
  }

 private:
  EncoderId id_;
};

}  // namespace

std::unique_ptr<ImageEncoder> MakeHog() { return std::make_unique<Hog>(); }

}  // namespace vicx::encoders
