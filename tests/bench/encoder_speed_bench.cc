// Encoder speed benchmark: milliseconds per frame on one thread for every registered encoder,
// on real arm-only frames (PNG decode excluded), and for the learned "pose-cnn" once on each
// kernel set this CPU has (core/linalg/kernels.h) beside the Eigen (OpenBLAS) path it falls
// back to elsewhere, in the same run: the ratio is the comparison. Prints a Markdown table.
//
//   encoder_speed_bench --frames DIR [--reps 40] [--max-frames 25]
//
// DIR holds PNG frames (an episode's arm/ folder). pose-cnn's weights are found on the encoder
// search path (VICX_ENCODER_PATH, then ./models).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "client/tools/cli.h"
#include "core/base/flags.h"
#include "core/base/math_threads.h"
#include "core/base/stats.h"
#include "core/encoders/encoder.h"
#include "core/encoders/pose_cnn.h"
#include "core/image/image.h"
#include "core/linalg/kernels.h"

using namespace vicx;

namespace {

// Median over `reps` passes of the mean ms per frame of one pass over `frames`.
absl::StatusOr<double> MsPerFrame(const ImageEncoder& enc, const std::vector<Image>& frames,
                                  int reps) {
  std::vector<double> pass_ms;
  ImageFeatures f;
  for (int r = 0; r < reps + 1; ++r) {  // the first pass warms caches and is not counted
    const auto t0 = std::chrono::steady_clock::now();
    for (const Image& im : frames) {
      if (absl::Status st = enc.Encode(im, &f); !st.ok()) return st;
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (r > 0) pass_ms.push_back(ms / double(frames.size()));
  }
  return LinearQuantile(std::move(pass_ms), 0.5);
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir;
  int reps = 40, max_frames = 25;
  FlagSet f("encoder_speed_bench", "Milliseconds per frame of each encoder, one thread.");
  f.String("frames", &dir, "directory of PNG arm-only frames (required)");
  f.Int("reps", &reps, "timed passes over the frames");
  f.Int("max-frames", &max_frames, "frames read from the directory");
  if (int rc = ParseOrExit(f, argc - 1, argv + 1); rc >= 0) return rc;
  if (absl::Status st = Required(dir, "--frames", "a directory of PNG frames"); !st.ok()) {
    return Fail(st);
  }
  if (reps < 1 || max_frames < 1) {
    return Fail(absl::InvalidArgumentError("--reps and --max-frames: must be >= 1"));
  }
  SetMathThreads(1);
  std::vector<std::string> paths;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".png") paths.push_back(e.path().string());
  }
  if (ec) return Fail(absl::InvalidArgumentError("--frames: " + dir + ": " + ec.message()));
  std::sort(paths.begin(), paths.end());
  if (paths.empty()) return Fail(absl::InvalidArgumentError("--frames: no .png in " + dir));
  if (int(paths.size()) > max_frames) paths.resize(size_t(max_frames));
  std::vector<Image> frames;
  for (const std::string& p : paths) {
    auto im = ReadPng(p);
    if (!im.ok()) return Fail(im.status());
    frames.push_back(*std::move(im));
  }
  std::printf("## Encoder speed: %zu frames %dx%d from %s, one thread, median of %d passes\n\n",
              frames.size(), frames[0].width, frames[0].height, dir.c_str(), reps);
  std::printf("| encoder | kernels | ms / frame | vs pose-cnn on Eigen |\n|---|---|---:|---:|\n");
  struct Row {
    std::string encoder, kernels;
    double ms;
  };
  std::vector<Row> rows;
  double eigen_ms = 0;
  for (const std::string& name : EncoderNames()) {
    auto enc = MakeEncoder(name);
    if (!enc.ok()) return Fail(enc.status());
    if (name != kPoseCnnName) {
      auto ms = MsPerFrame(**enc, frames, reps);
      if (!ms.ok()) return Fail(ms.status());
      rows.push_back({name, "-", *ms});
      continue;
    }
    for (auto k :
         {linalg::KernelSet::kAvx512, linalg::KernelSet::kAvx2, linalg::KernelSet::kEigen}) {
      if (!linalg::KernelSetAvailable(k)) continue;
      linalg::SetKernelSet(k);
      auto ms = MsPerFrame(**enc, frames, reps);
      const std::string kernels = linalg::ActiveKernelSet();
      linalg::SetKernelSet(linalg::KernelSet::kAuto);
      if (!ms.ok()) return Fail(ms.status());
      rows.push_back({name, kernels, *ms});
      if (k == linalg::KernelSet::kEigen) eigen_ms = *ms;
    }
  }
  for (const Row& r : rows) {
    std::printf("| %s | %s | %.3f | %s |\n", r.encoder.c_str(), r.kernels.c_str(), r.ms,
                eigen_ms > 0 ? absl::StrFormat("%.2fx", eigen_ms / r.ms).c_str() : "-");
  }
  return 0;
}
