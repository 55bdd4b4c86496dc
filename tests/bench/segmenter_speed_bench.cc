// Arm segmenter speed benchmark: milliseconds per full-scene frame of the learned segmenter on
// one thread, in process on each kernel set this CPU has (core/linalg/kernels.h), beside the
// colour key and background difference on the same frames; and, with --server, what a running
// vicx-server (started with --segmenter and --encode-threads 1) reports as its `segment` stage
// for FULL_SCENE requests of the same frames, and what a request costs it with and without
// segmentation, in the same run. Prints Markdown tables.
//
//   segmenter_speed_bench --frames DIR --segmenter DIR [--server HOST:PORT] [--reps 20]
//
// DIR holds PNG frames of the full scene (an episode's rgb/ folder).
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "client/rpc/translator_client.h"
#include "client/tools/cli.h"
#include "core/base/flags.h"
#include "core/base/math_threads.h"
#include "core/base/stats.h"
#include "core/image/segment.h"
#include "core/image/video.h"
#include "core/linalg/kernels.h"
#include "core/segmenter/arm_segmenter.h"
#include "proto/frame_codec.h"

using namespace vicx;
namespace pb = vicx::v1;

namespace {

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Median over `reps` passes of the mean ms per frame of one pass of `fn` over the frames.
absl::StatusOr<double> MsPerFrame(const std::vector<Image>& frames, int reps,
                                  const std::function<absl::Status(const Image&)>& fn) {
  std::vector<double> pass_ms;
  for (int r = 0; r < reps + 1; ++r) {  // the first pass warms caches and is not counted
    const auto t0 = std::chrono::steady_clock::now();
    for (const Image& im : frames) {
      if (absl::Status st = fn(im); !st.ok()) return st;
    }
    if (r > 0) pass_ms.push_back(Ms(t0) / double(frames.size()));
  }
  return LinearQuantile(std::move(pass_ms), 0.5);
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir, seg_dir, server;
  int reps = 20, max_frames = 25;
  FlagSet f("segmenter_speed_bench",
            "Milliseconds per frame of the learned arm segmenter, in process and on a server.");
  f.String("frames", &dir, "directory of full-scene PNG frames (required)");
  f.String("segmenter", &seg_dir, "learned segmenter directory (required)");
  f.String("server", &server, "a vicx-server with --segmenter to time as well");
  f.Int("reps", &reps, "timed passes over the frames (and requests to the server)");
  f.Int("max-frames", &max_frames, "frames read from the directory");
  if (int rc = ParseOrExit(f, argc - 1, argv + 1); rc >= 0) return rc;
  if (absl::Status st = Required(dir, "--frames", "a directory of PNG frames"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(seg_dir, "--segmenter", "a segmenter directory"); !st.ok())
    return Fail(st);
  if (reps < 1 || max_frames < 1)
    return Fail(absl::InvalidArgumentError("--reps and --max-frames: must be >= 1"));
  SetMathThreads(1);
  auto frames = ReadVideoFrames(dir, 100000);
  if (!frames.ok()) return Fail(frames.status());
  if (int(frames->size()) > max_frames) frames->resize(size_t(max_frames));
  auto seg = ArmSegmenter::Load(seg_dir);
  if (!seg.ok()) return Fail(seg.status());
  std::printf("## Segmenter speed: %zu frames %dx%d from %s, one thread, median of %d passes\n\n",
              frames->size(), (*frames)[0].width, (*frames)[0].height, dir.c_str(), reps);
  std::printf("| method | kernels | ms / frame | vs learned on Eigen |\n|---|---|---:|---:|\n");
  struct Row {
    std::string method, kernels;
    double ms;
  };
  std::vector<Row> rows;
  double eigen_ms = 0;
  for (auto k : {linalg::KernelSet::kAvx512, linalg::KernelSet::kAvx2, linalg::KernelSet::kEigen}) {
    if (!linalg::KernelSetAvailable(k)) continue;
    linalg::SetKernelSet(k);
    auto ms = MsPerFrame(*frames, reps, [&](const Image& im) { return (*seg)->Mask(im).status(); });
    const std::string kernels = linalg::ActiveKernelSet();
    linalg::SetKernelSet(linalg::KernelSet::kAuto);
    if (!ms.ok()) return Fail(ms.status());
    rows.push_back({"learned", kernels, *ms});
    if (k == linalg::KernelSet::kEigen) eigen_ms = *ms;
  }
  ColorKeySegmentation key;
  key.colors = {{200, 40, 40}};
  auto key_ms =
      MsPerFrame(*frames, reps, [&](const Image& im) { return MaskByColorKey(im, key).status(); });
  if (!key_ms.ok()) return Fail(key_ms.status());
  rows.push_back({"color-key", "-", *key_ms});
  const BackgroundSegmentation plate{(*frames)[0], 30};
  auto bg_ms = MsPerFrame(*frames, reps,
                          [&](const Image& im) { return MaskByBackground(im, plate).status(); });
  if (!bg_ms.ok()) return Fail(bg_ms.status());
  rows.push_back({"background", "-", *bg_ms});
  for (const Row& r : rows) {
    std::printf("| %s | %s | %.3f | %s |\n", r.method.c_str(), r.kernels.c_str(), r.ms,
                eigen_ms > 0 ? absl::StrFormat("%.2fx", eigen_ms / r.ms).c_str() : "-");
  }
  if (server.empty()) return 0;

  ClientOptions co;
  co.address = server;
  co.deadline = std::chrono::seconds(60);
  auto client = TranslatorClient::Connect(co);
  if (!client.ok()) return Fail(client.status());
  pb::TranslateVideoRequest full, arm;
  if (absl::Status st = EncodeFrames(*frames, pb::IMAGE_ENCODING_PNG, full.mutable_frames());
      !st.ok())
    return Fail(st);
  full.mutable_options()->set_input_kind(pb::INPUT_KIND_FULL_SCENE);
  full.mutable_options()->mutable_segmentation()->set_method(pb::Segmentation::METHOD_LEARNED);
  std::vector<Image> cut;
  for (const Image& im : *frames) {
    auto m = (*seg)->Mask(im);
    if (!m.ok()) return Fail(m.status());
    cut.push_back(*ArmOnlyUnderMask(im, *m));
  }
  if (absl::Status st = EncodeFrames(cut, pb::IMAGE_ENCODING_PNG, arm.mutable_frames()); !st.ok())
    return Fail(st);
  std::vector<double> segment_ms, full_ms, arm_ms;
  const double n = double(frames->size());
  for (int r = 0; r < reps + 1; ++r) {
    auto a = (*client)->TranslateVideo(full);
    if (!a.ok()) return Fail(a.status());
    auto b = (*client)->TranslateVideo(arm);
    if (!b.ok()) return Fail(b.status());
    if (r == 0) continue;
    segment_ms.push_back(a->timings().segment_ms() / n);
    full_ms.push_back(a->timings().total_ms() / n);
    arm_ms.push_back(b->timings().total_ms() / n);
  }
  std::printf(
      "\n## Through the server %s: %d requests of each kind, alternating, medians per frame\n\n"
      "| | ms / frame |\n|---|---:|\n| segment stage (FULL_SCENE, METHOD_LEARNED) | %.3f |\n"
      "| whole request, FULL_SCENE | %.3f |\n| whole request, the same frames cut out here "
      "(ARM_ONLY) | %.3f |\n",
      server.c_str(), reps, LinearQuantile(segment_ms, 0.5), LinearQuantile(full_ms, 0.5),
      LinearQuantile(arm_ms, 0.5));
  return 0;
}
