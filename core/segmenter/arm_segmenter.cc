#include "core/segmenter/arm_segmenter.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/json_fields.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/linalg/conv2d.h"

namespace vicx {
namespace {

linalg::Conv2dShape ShapeOf(const ArmSegmenterConv& c) { return {c.in, c.out, c.kernel, c.stride}; }

// [h, w, ca] and [h, w, cb] -> [h, w, ca + cb].
std::vector<float> ConcatChannels(const std::vector<float>& a, int ca, const std::vector<float>& b,
                                  int cb, int h, int w) {
  std::vector<float> out(size_t(h) * w * (ca + cb));
  for (size_t p = 0; p < size_t(h) * w; ++p) {
    std::copy_n(&a[p * ca], ca, &out[p * (ca + cb)]);
    std::copy_n(&b[p * cb], cb, &out[p * (ca + cb) + ca]);
  }
  return out;
}

absl::Status CheckRgb(const Image& rgb, const char* what) {
  if (rgb.channels != 3 || rgb.width <= 0 || rgb.height <= 0 ||
      rgb.pixels.size() != size_t(rgb.width) * rgb.height * 3) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": expected an RGB image, got ", rgb.width,
                                                   " x ", rgb.height, " x ", rgb.channels));
  }
  return absl::OkStatus();
}

}  // namespace

struct ArmSegmenter::Net {
  std::vector<linalg::Conv2d> encoder;
  linalg::Conv2d dec2, dec1, head;
};

std::vector<float> ArmSegmenterInput(const Image& rgb) {
  std::vector<float> x(rgb.pixels.size());
  for (size_t i = 0; i < x.size(); ++i) x[i] = (float(rgb.pixels[i]) - 128.f) / 64.f;
  return x;
}

std::vector<float> ResizeLogits(const std::vector<float>& in, int h, int w, int oh, int ow) {
  std::vector<float> out(size_t(oh) * ow);
  auto source = [](int dst, int n_in, int n_out, int* i0, int* i1, float* t) {
    const float s = std::max(0.f, (float(dst) + 0.5f) * float(n_in) / float(n_out) - 0.5f);
    *i0 = std::min(int(s), n_in - 1);
    *i1 = std::min(*i0 + 1, n_in - 1);
    *t = s - float(*i0);
  };
  // The columns' sources are the same on every row: found once.
  const size_t cols = static_cast<size_t>(ow);
  std::vector<int> x0(cols), x1(cols);
  std::vector<float> tx(cols);
  for (int x = 0; x < ow; ++x) source(x, w, ow, &x0[size_t(x)], &x1[size_t(x)], &tx[size_t(x)]);
  for (int y = 0; y < oh; ++y) {
    int y0, y1;
    float ty;
    source(y, h, oh, &y0, &y1, &ty);
    const float* r0 = &in[size_t(y0) * w];
    const float* r1 = &in[size_t(y1) * w];
    for (size_t x = 0; x < cols; ++x) {
      const float top = r0[x0[x]] * (1 - tx[x]) + r0[x1[x]] * tx[x];
      const float bottom = r1[x0[x]] * (1 - tx[x]) + r1[x1[x]] * tx[x];
      out[size_t(y) * ow + x] = top * (1 - ty) + bottom * ty;
    }
  }
  return out;
}

double MaskIoU(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.channels != 1 || b.channels != 1 ||
      a.pixels.size() != b.pixels.size()) {
    return -1;
  }
  int64_t inter = 0, uni = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    const bool pa = a.pixels[i] > 24, pb = b.pixels[i] > 24;
    inter += pa && pb;
    uni += pa || pb;
  }
  return uni == 0 ? 1.0 : double(inter) / double(uni);
}

ArmSegmenter::ArmSegmenter(std::unique_ptr<Net> net, std::string sha256)
    : net_(std::move(net)), sha256_(std::move(sha256)) {}
ArmSegmenter::~ArmSegmenter() = default;

absl::StatusOr<ArmSegmenterCalibration> ReadArmSegmenterCalibration(
    const std::string& dir, const std::string& weights_sha256) {
  const std::string path = JoinPath(dir, kArmSegmenterCalibrationFile);
  ArmSegmenterCalibration c;
  if (!PathExists(path)) return c;
  VICX_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseJsonObject(
      text, path,
      [&](const nlohmann::json& j,
          const std::string& p) -> absl::StatusOr<ArmSegmenterCalibration> {
        JsonFields f(j, p, "");
        VICX_ASSIGN_OR_RETURN(std::string format, f.String("format"));
        if (format != kArmSegmenterCalibrationFormat) {
          return f.Bad("format", absl::StrCat("is '", format, "', expected '",
                                              kArmSegmenterCalibrationFormat, "'"));
        }
        VICX_ASSIGN_OR_RETURN(std::string sha, f.String("weights_sha256"));
        if (sha != weights_sha256) {
          return f.Bad("weights_sha256",
                       absl::StrCat("is ", sha, ", but the weights beside it are ", weights_sha256,
                                    " (calibrated for others)"));
        }
        VICX_ASSIGN_OR_RETURN(c.logit_threshold, f.Number("logit_threshold"));
        if (std::abs(c.logit_threshold) > kArmSegmenterMaxThreshold) {
          return f.Bad("logit_threshold", "is outside -20..20");
        }
        if (f.Has("chosen_on")) {
          VICX_ASSIGN_OR_RETURN(c.chosen_on, f.String("chosen_on"));
        }
        return c;
      });
}

absl::Status WriteArmSegmenterCalibration(const std::string& dir, const std::string& weights_sha256,
                                          const ArmSegmenterCalibration& c) {
  if (!(std::abs(c.logit_threshold) <= kArmSegmenterMaxThreshold)) {
    return absl::InvalidArgumentError("logit_threshold: must be within -20..20");
  }
  const nlohmann::json j = {{"format", kArmSegmenterCalibrationFormat},
                            {"weights_sha256", weights_sha256},
                            {"logit_threshold", c.logit_threshold},
                            {"chosen_on", c.chosen_on}};
  return WriteFileAtomic(JoinPath(dir, kArmSegmenterCalibrationFile), j.dump(1) + "\n");
}

absl::StatusOr<std::unique_ptr<ArmSegmenter>> ArmSegmenter::Load(const std::string& dir) {
  const std::string path = JoinPath(dir, kArmSegmenterWeightsFile);
  VICX_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  VICX_ASSIGN_OR_RETURN(std::unique_ptr<ArmSegmenter> seg, FromBytes(bytes, path));
  VICX_ASSIGN_OR_RETURN(const ArmSegmenterCalibration c,
                        ReadArmSegmenterCalibration(dir, seg->sha256()));
  seg->threshold_ = c.logit_threshold;
  return seg;
}

absl::StatusOr<std::unique_ptr<ArmSegmenter>> ArmSegmenter::FromBytes(const std::string& bytes,
                                                                      const std::string& source) {
  VICX_ASSIGN_OR_RETURN(std::vector<NamedTensor> tensors, DecodeSafetensors(bytes, source));
  TensorTable table(tensors, source, "arm segmenter");
  auto layer = [&](const ArmSegmenterConv& c) -> absl::StatusOr<linalg::Conv2d> {
    const std::string n = c.name;
    VICX_ASSIGN_OR_RETURN(const NamedTensor* w,
                          table.Take(n + ".weight", {c.out, c.in, c.kernel, c.kernel}));
    VICX_ASSIGN_OR_RETURN(const NamedTensor* b, table.Take(n + ".bias", {c.out}));
    return linalg::PackConv2d(ShapeOf(c), w->data.data(), b->data.data());
  };
  auto net = std::make_unique<Net>();
  for (const ArmSegmenterConv& c : kArmSegmenterEncoder) {
    VICX_ASSIGN_OR_RETURN(linalg::Conv2d l, layer(c));
    net->encoder.push_back(std::move(l));
  }
  VICX_ASSIGN_OR_RETURN(net->dec2, layer(kArmSegmenterDec2));
  VICX_ASSIGN_OR_RETURN(net->dec1, layer(kArmSegmenterDec1));
  VICX_ASSIGN_OR_RETURN(net->head, layer(kArmSegmenterHead));
  VICX_RETURN_IF_ERROR(table.CheckAllTaken());
  return std::unique_ptr<ArmSegmenter>(new ArmSegmenter(std::move(net), Sha256Hex(bytes)));
}

absl::StatusOr<std::vector<float>> ArmSegmenter::Logits(const Image& rgb) const {
  VICX_RETURN_IF_ERROR(CheckRgb(rgb, "ArmSegmenter::Logits"));
  if (rgb.width % 8 != 0 || rgb.height % 8 != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("ArmSegmenter::Logits: sides must be multiples "
                     "of 8, got ",
                     rgb.width, " x ", rgb.height));
  }
  std::vector<float> cols, x = ArmSegmenterInput(rgb), e1, e2, e3, e4;
  int h = rgb.height, w = rgb.width, h1, w1, h2, w2, h3, w3;
  linalg::ApplyConv2d(net_->encoder[0], true, x, h, w, &e1, &h1, &w1, &cols);
  linalg::ApplyConv2d(net_->encoder[1], true, e1, h1, w1, &e2, &h2, &w2, &cols);
  linalg::ApplyConv2d(net_->encoder[2], true, e2, h2, w2, &e3, &h3, &w3, &cols);
  linalg::ApplyConv2d(net_->encoder[3], true, e3, h3, w3, &e4, &h3, &w3, &cols);
  const int c4 = kArmSegmenterEncoder[3].out, c2 = kArmSegmenterEncoder[1].out,
            c1 = kArmSegmenterEncoder[0].out, cd2 = kArmSegmenterDec2.out;
  std::vector<float> d2, d1, logits;
  x = ConcatChannels(linalg::Upsample2Nearest(e4, h3, w3, c4), c4, e2, c2, h2, w2);
  linalg::ApplyConv2d(net_->dec2, true, x, h2, w2, &d2, &h, &w, &cols);
  x = ConcatChannels(linalg::Upsample2Nearest(d2, h2, w2, cd2), cd2, e1, c1, h1, w1);
  linalg::ApplyConv2d(net_->dec1, true, x, h1, w1, &d1, &h, &w, &cols);
  linalg::ApplyConv2d(net_->head, false, d1, h1, w1, &logits, &h, &w, &cols);
  return logits;
}

absl::StatusOr<Image> ArmSegmenter::Mask(const Image& rgb) const {
  VICX_RETURN_IF_ERROR(CheckRgb(rgb, "ArmSegmenter::Mask"));
  const bool square = rgb.width == kArmSegmenterInput && rgb.height == kArmSegmenterInput;
  absl::StatusOr<std::vector<float>> logits;
  if (square) {
    logits = Logits(rgb);  // a render's own size: no copy
  } else {
    VICX_ASSIGN_OR_RETURN(const Image in, ResizeImage(rgb, kArmSegmenterInput, kArmSegmenterInput));
    logits = Logits(in);
  }
  VICX_RETURN_IF_ERROR(logits.status());
  const int side = kArmSegmenterInput / 2;
  const std::vector<float> full = ResizeLogits(*logits, side, side, rgb.height, rgb.width);
  Image mask(rgb.width, rgb.height, 1);
  const float t = float(threshold_);
  for (size_t i = 0; i < full.size(); ++i) mask.pixels[i] = full[i] > t ? 255 : 0;
  return mask;
}

}  // namespace vicx
