// `make_fuzz_seeds DIR`: writes the fuzzers' seed corpus, DIR/<target>/seed-*, with our own
// writers (frame codec, safetensors, model.json, store), so that every seed is an input the
// loaders accept and the fuzzer starts from deep inside each format. Run once; the output is
// committed under tests/fuzz/corpus/, next to the regression inputs (regress-*) found since.
#include <cstdio>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/base/status_macros.h"
#include "core/calibration/calibration.h"
#include "core/data/store.h"
#include "core/testing/arm_segmenter_test_util.h"
#include "core/testing/pose_cnn_test_util.h"
#include "core/testing/v2t_test_util.h"
#include "core/v2t/model.h"
#include "proto/frame_codec.h"
#include "tests/fuzz/fuzz_input.h"
#include "vicx/v1/translator.pb.h"

namespace vicx {
namespace {

Image Gradient(int w, int h) {
  Image img(w, h, 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = img.row(y) + 3 * x;
      p[0] = uint8_t(x * 255 / w);
      p[1] = uint8_t(y * 255 / h);
      p[2] = uint8_t((x + y) % 2 ? 200 : 20);
    }
  }
  return img;
}

std::string Jpeg(const Image& img) {
  cv::Mat m(img.height, img.width, CV_8UC3, const_cast<uint8_t*>(img.pixels.data()));
  std::vector<uchar> buf;
  cv::imencode(".jpg", m, buf);
  return std::string(buf.begin(), buf.end());
}

absl::Status Frames(const std::string& dir) {
  v1::TranslateVideoRequest png;
  for (int f = 0; f < 2; ++f)
    *png.add_frames() = *EncodeFrame(Gradient(16, 16), v1::IMAGE_ENCODING_PNG);
  png.mutable_options()->set_num_refs(5);
  v1::TranslateVideoRequest raw;
  *raw.add_frames() = *EncodeFrame(Gradient(8, 8), v1::IMAGE_ENCODING_RAW_RGB8);
  v1::TranslateVideoRequest jpeg;
  v1::Frame* j = jpeg.add_frames();
  j->set_encoding(v1::IMAGE_ENCODING_JPEG);
  j->set_data(Jpeg(Gradient(16, 16)));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-request-png"), png.SerializeAsString()));
  v1::TranslateVideoRequest masked = png;  // frames with their robot masks
  for (v1::Frame& f : *masked.mutable_frames()) f.set_mask(*EncodePng(Image(16, 16, 1)));
  VICX_RETURN_IF_ERROR(
      WriteFileAtomic(JoinPath(dir, "seed-request-png-masks"), masked.SerializeAsString()));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-request-raw"), raw.SerializeAsString()));
  VICX_RETURN_IF_ERROR(
      WriteFileAtomic(JoinPath(dir, "seed-request-jpeg"), jpeg.SerializeAsString()));
  VICX_RETURN_IF_ERROR(
      WriteFileAtomic(JoinPath(dir, "seed-image-png"), "I" + *EncodePng(Gradient(16, 16))));
  VICX_RETURN_IF_ERROR(
      WriteFileAtomic(JoinPath(dir, "seed-image-jpeg"), "I" + Jpeg(Gradient(16, 16))));
  // Found by hand before the fuzzers ran: a PNG whose header claims 30000 x 30000 made OpenCV
  // allocate 2.7 GB before our size check (the header is now checked first).
  std::string bomb = *EncodePng(Gradient(16, 16));
  bomb.replace(16, 8, std::string("\0\0\x75\x30\0\0\x75\x30", 8));
  v1::TranslateVideoRequest bomb_req;
  v1::Frame* b = bomb_req.add_frames();
  b->set_encoding(v1::IMAGE_ENCODING_PNG);
  b->set_data(bomb);
  VICX_RETURN_IF_ERROR(
      WriteFileAtomic(JoinPath(dir, "regress-png-claims-30000x30000"), "I" + bomb));
  return WriteFileAtomic(JoinPath(dir, "regress-request-png-claims-30000x30000"),
                         bomb_req.SerializeAsString());
}

absl::Status Model(const std::string& dir, const std::string& scratch) {
  v2t::Architecture a = testing::TinyArch(12);
  a.window = 8;
  v2t::ModelMeta m;
  m.arch = a;
  m.encoder_id = "silhouette/v1[grid=2]{}";
  m.layout = {2, 2, 2, a.image_dim - 8};
  m.bounds.lo = {-0.5f, -0.25f, 0.0f, 0.0f};
  m.bounds.hi = {0.5f, 0.75f, 1.5f, 1.0f};
  const std::string model_dir = JoinPath(scratch, "model");
  VICX_RETURN_IF_ERROR(testing::WriteModelDir(model_dir, m, testing::RandomTensors(a, 1)));
  VICX_ASSIGN_OR_RETURN(std::string json, ReadFile(JoinPath(model_dir, v2t::kModelJson)));
  VICX_ASSIGN_OR_RETURN(std::string weights, ReadFile(JoinPath(model_dir, m.weights_file)));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-tiny-model"), json + '\0' + weights));
  return WriteFileAtomic(JoinPath(dir, "seed-tiny-model"), json + '\0' + weights);
}

absl::Status Calibration(const std::string& dir, const std::string& scratch) {
  // A gate, a window check and a gripper head (a camera that maps the workspace onto a 16 x 16
  // frame).
  calib::Calibration c;
  c.gate = {true, 0.5, 0.75, "seed", 20, 0.5, 2};
  c.window = {true, 0.11, "seed"};
  c.store_id = "0123456789abcdef";
  c.store_mask_width = c.store_mask_height = 16;
  calib::GripperHead& h = c.gripper;
  h.enabled = true;
  h.image_width = h.image_height = 16;
  h.camera = {16, 0, 0, 8, 0, 16, 0, 8, 0, 0, 0, 1};
  h.search_half_width = 4;
  h.search_above = 2;
  h.search_below = 8;
  h.crop_width = h.crop_height = 3;
  h.weights.assign(9, -0.1f);
  h.bias = 1;
  const std::string model_dir = JoinPath(scratch, "calibrated");
  VICX_RETURN_IF_ERROR(MakeDirs(model_dir));
  VICX_RETURN_IF_ERROR(calib::WriteCalibration(model_dir, c));
  VICX_ASSIGN_OR_RETURN(const std::string json,
                        ReadFile(JoinPath(model_dir, calib::kCalibrationJson)));
  VICX_ASSIGN_OR_RETURN(const calib::Calibration read, calib::DecodeCalibrationJson(json, "x"));
  VICX_ASSIGN_OR_RETURN(const std::string tensors,
                        ReadFile(JoinPath(model_dir, read.tensors_file)));
  return WriteFileAtomic(JoinPath(dir, "seed-gate-and-gripper-head"), json + '\0' + tensors);
}

absl::Status Store(const std::string& dir, const std::string& scratch) {
  std::vector<StoreEpisode> episodes = {{"ep0", "reach", "canonical"},
                                        {"ep1", "door-close", "industrial"}};
  ShardData d;
  d.dim = 4;
  d.patch_dim = 3;
  for (int r = 0; r < 6; ++r) {
    const float c = 0.5f;  // a unit vector
    d.features.insert(d.features.end(), {c, c, c, r % 2 ? -c : c});
    d.patches.insert(d.patches.end(), {float(r), 0.5f, 0.25f});
    d.states.insert(d.states.end(), {0.1f * r, 0.6f, 0.2f, r % 2 ? 1.0f : 0.0f});
    d.episode.push_back(uint32_t(r / 3));
    d.frame.push_back(uint32_t(r % 3));
  }
  const std::string store_dir = JoinPath(scratch, "store");
  VICX_RETURN_IF_ERROR(WriteStore(store_dir, "silhouette/v1[grid=2]{}", episodes, {d}, {}));
  VICX_ASSIGN_OR_RETURN(std::string manifest, ReadFile(JoinPath(store_dir, "manifest.json")));
  VICX_ASSIGN_OR_RETURN(std::string shard, ReadFile(JoinPath(store_dir, "shard-00000.bin")));
  return WriteFileAtomic(JoinPath(dir, "seed-tiny-store"), manifest + '\0' + shard);
}

std::string Http(const std::string& status, const std::string& body) {
  return absl::StrCat("HTTP/1.1 ", status,
                      "\r\nContent-Type: application/json\r\nContent-Length: ", body.size(),
                      "\r\n\r\n", body);
}

absl::Status HttpPlan(const std::string& dir) {
  const std::string png = absl::Base64Escape(*EncodePng(Gradient(8, 8)));
  const nlohmann::json frames = {{"kind", "arm_only"},
                                 {"frames", {{{"png_base64", png}}, {{"png_base64", png}}}}};
  const std::string body = frames.dump();
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-frames"), Http("200 OK", body)));
  const size_t half = body.size() / 2;
  const std::string chunked =
      absl::StrCat("HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n", absl::Hex(half), "\r\n",
                   body.substr(0, half), "\r\n", absl::Hex(body.size() - half), ";ext=1\r\n",
                   body.substr(half), "\r\n0\r\n\r\n");
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-chunked"), chunked));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-mp4-not-a-video"),
                                       Http("200 OK", R"({"mp4_base64": "AAAAGGZ0eXBtcDQy"})")));
  VICX_RETURN_IF_ERROR(
      WriteFileAtomic(JoinPath(dir, "seed-error"),
                      Http("503 Service Unavailable", R"({"error": "model overloaded"})")));
  // Found by hand before the fuzzers ran (each ended the process): a chunk size near 2^64
  // wrapped the bounds check, and a non-string "kind" threw from nlohmann::json.
  VICX_RETURN_IF_ERROR(WriteFileAtomic(
      JoinPath(dir, "regress-chunk-size-wraps"),
      "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\nffffffffffffffff\r\nab\r\n0\r\n\r\n"));
  return WriteFileAtomic(JoinPath(dir, "regress-kind-not-a-string"),
                         Http("200 OK", R"({"kind": 3, "frames": []})"));
}

// A valid pose-cnn weights file, the same with one tensor's shape changed, and one cut short.
absl::Status Encoder(const std::string& dir) {
  std::vector<NamedTensor> w = testing::PoseCnnRandomWeights(3);
  VICX_ASSIGN_OR_RETURN(const std::string good, EncodeSafetensors(w, {}));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-weights"), good));
  w[0].shape[0] += 1;
  w[0].data.resize(w[0].data.size() + w[0].data.size() / (w[0].shape[0] - 1));
  VICX_ASSIGN_OR_RETURN(const std::string reshaped, EncodeSafetensors(w, {}));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-weights-wrong-shape"), reshaped));
  return WriteFileAtomic(JoinPath(dir, "seed-weights-truncated"), good.substr(0, good.size() / 2));
}

// A valid arm segmenter weights file, one whose only tensor has the wrong shape, and the head of
// a valid one (its header and a little data).
absl::Status Segmenter(const std::string& dir) {
  std::vector<NamedTensor> w = testing::ArmSegmenterRandomWeights(3);
  VICX_ASSIGN_OR_RETURN(const std::string good, EncodeSafetensors(w, {}));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-weights"), good));
  NamedTensor odd = w[0];
  odd.shape[0] += 1;
  odd.data.resize(odd.data.size() + odd.data.size() / (odd.shape[0] - 1));
  VICX_ASSIGN_OR_RETURN(const std::string reshaped, EncodeSafetensors({odd}, {}));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "seed-weights-wrong-shape"), reshaped));
  return WriteFileAtomic(JoinPath(dir, "seed-weights-truncated"), good.substr(0, 4096));
}

absl::Status WriteAllSeeds(const std::string& root) {
  const std::string scratch = JoinPath(root, ".scratch");
  for (const char* t :
       {"frames", "model", "calibration", "store", "http_plan", "encoder", "segmenter"}) {
    VICX_RETURN_IF_ERROR(MakeDirs(JoinPath(root, t)));
  }
  VICX_RETURN_IF_ERROR(MakeDirs(scratch));
  VICX_RETURN_IF_ERROR(Frames(JoinPath(root, "frames")));
  VICX_RETURN_IF_ERROR(Model(JoinPath(root, "model"), scratch));
  VICX_RETURN_IF_ERROR(Calibration(JoinPath(root, "calibration"), scratch));
  VICX_RETURN_IF_ERROR(Store(JoinPath(root, "store"), scratch));
  VICX_RETURN_IF_ERROR(HttpPlan(JoinPath(root, "http_plan")));
  VICX_RETURN_IF_ERROR(Encoder(JoinPath(root, "encoder")));
  VICX_RETURN_IF_ERROR(Segmenter(JoinPath(root, "segmenter")));
  std::error_code ec;
  std::filesystem::remove_all(scratch, ec);
  return absl::OkStatus();
}

}  // namespace
}  // namespace vicx

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_fuzz_seeds DIR\n");
    return 2;
  }
  const absl::Status st = vicx::WriteAllSeeds(argv[1]);
  if (!st.ok()) {
    std::fprintf(stderr, "make_fuzz_seeds: %s\n", std::string(st.message()).c_str());
    return 1;
  }
  return 0;
}
