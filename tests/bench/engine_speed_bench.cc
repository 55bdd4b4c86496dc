// V2T-ICON engine speed: the Eigen engine against the LibTorch model on the same weights.
//
//   engine_speed_bench [--model DIR] [--reps 30] [--threads 1]
//
// One window of `window` frames with `max_refs` references per frame, at batch 1 and batch 8,
// timed for the engine (core/v2t) with the vector kernels it picks on this CPU (core/v2t/
// kernels.h) and with the Eigen code it falls back to elsewhere (OpenBLAS products), and for
// the LibTorch module (client/model/train), with the same BLAS thread count. The configurations
// take turns (InterleavedMedianMs), so that a shared machine's drifting speed falls on all of them
// alike; medians are reported. Without --model a freshly initialised model of the shipped
// architecture's shape is used (speed does not depend on the weights' values). Also reported: the
// achieved GFLOP/s (multiply-adds counted as 2 flops, from the architecture) against this machine's
// GEMM peak measured here before the forwards (OpenBLAS sgemm 1024^3). The literal LibTorch column
// is the doc computed as written (the full [query, refs] sequence with its mask, every round): what
// a direct port of the paper's forward pass costs.
#include <torch/torch.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <vector>

#include "client/model/train/model.h"
#include "core/base/flags.h"
#include "core/base/rng.h"
#include "core/linalg/kernels.h"
#include "core/v2t/engine.h"

extern "C" void openblas_set_num_threads(int);
// OpenBLAS's sgemm, the kernel the engine's products run on (the core libraries route Eigen's large
// products to it; this file's own Eigen code does not).
extern "C" void sgemm_(const char* transa, const char* transb, const int* m, const int* n,
                       const int* k, const float* alpha, const float* a, const int* lda,
                       const float* b, const int* ldb, const float* beta, float* c, const int* ldc);

using namespace vicx;

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename F>
double MedianMs(int reps, F&& f) {
  f();  // warm-up
  std::vector<double> ms;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return Median(ms);
}

// Median ms of each of `fns` over `reps` timed calls. The functions take turns in rounds (one
// untimed warm-up call, then 3 timed ones each, so each is timed with its own data in cache),
// so that a shared machine's drifting speed falls on all of them alike.
std::vector<double> InterleavedMedianMs(int reps, const std::vector<std::function<void()>>& fns) {
  constexpr int kPerTurn = 3;
  std::vector<std::vector<double>> ms(fns.size());
  for (int done = 0; done < reps; done += kPerTurn) {
    for (size_t j = 0; j < fns.size(); ++j) {
      fns[j]();
      for (int i = 0; i < kPerTurn && done + i < reps; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        fns[j]();
        ms[j].push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
      }
    }
  }
  std::vector<double> med;
  for (auto& v : ms) med.push_back(Median(v));
  return med;
}

// Flops (a multiply-add is 2) of one window's forward as the engine computes it: the reference
// stream once (its last block only needs keys and values), the query token every round.
double WindowFlops(const v2t::Architecture& a, int T, int N) {
  const double d = a.hidden, D = a.image_dim, m = a.mlp_ratio * d;
  const double block_token = 2 * (3 * d * d + d * d + 2 * d * m);  // projections + MLP
  auto attn = [&](double queries, double keys) { return 2 * 2 * queries * keys * d; };
  double f = 2 * T * D * d + 2 * T * N * (D * d + 4 * d);        // embeddings
  f += (a.ref_layers - 1) * T * (N * block_token + attn(N, N));  // reference stream
  f += T * N * 2 * 2 * d * d;                                    // its last K and V
  for (int k = 0; k < a.rounds; ++k) {
    f += a.ref_layers * T * (block_token + attn(1, N + 1));  // query token
    f += a.temp_layers * (T * block_token + attn(T, T));     // temporal
    if (k + 1 < a.rounds) f += 2 * T * 2 * d * d;            // fuse
  }
  return f + 2 * T * d * 4;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_dir;
  int64_t reps = 30, threads = 1;
  FlagSet flags("engine_speed_bench", "Eigen engine vs LibTorch on one V2T-ICON window.");
  flags.String("model", &model_dir, "model directory (default: a fresh model, shipped shape)");
  flags.Int("reps", &reps, "timed forwards per configuration (median reported)");
  flags.Int("threads", &threads, "BLAS / LibTorch threads");
  if (auto st = flags.Parse(argc - 1, argv + 1); !st.ok() || flags.help_requested()) {
    std::fputs(st.ok() ? flags.Usage().c_str() : std::string(st.message()).c_str(), stderr);
    return 2;
  }
  if (reps < 1 || threads < 1 || threads > 64) {
    std::fputs("--reps must be >= 1 and --threads within 1..64\n", stderr);
    return 2;
  }
  openblas_set_num_threads(int(threads));
  torch::set_num_threads(int(threads));
  torch::manual_seed(7);

  v2t::ModelMeta meta;
  if (!model_dir.empty()) {
    auto m = v2t::ReadModelJson(model_dir + "/model.json");
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", std::string(m.status().message()).c_str());
      return 1;
    }
    meta = *m;
  } else {
    meta.arch.hidden = 128;
    meta.arch.heads = 4;
    meta.arch.ref_layers = meta.arch.temp_layers = 2;
    meta.arch.rounds = 2;
    for (int k = 0; k < kStateDim; ++k) meta.bounds.lo[k] = -1, meta.bounds.hi[k] = 1;
    meta.encoder_id = "bench";
    meta.layout = {16, 16, 4, 256};
  }
  const v2t::Architecture& a = meta.arch;
  train::V2tIcon net(a);
  if (!model_dir.empty()) {
    auto w = ReadSafetensors(model_dir + "/" + meta.weights_file);
    if (!w.ok() || !net->LoadNamedTensors(*w).ok()) {
      std::fputs("cannot load the model's weights\n", stderr);
      return 1;
    }
  }
  net->eval();
  auto engine = v2t::Engine::FromTensors(meta, net->ToNamedTensors());
  if (!engine.ok()) {
    std::fprintf(stderr, "%s\n", std::string(engine.status().message()).c_str());
    return 1;
  }

  // GEMM peak: OpenBLAS sgemm, 1024^3, the same kernel and thread count the engine gets.
  const int g = 1024;
  const float one = 1, zero = 0;
  const Eigen::MatrixXf A = Eigen::MatrixXf::Random(g, g), B = Eigen::MatrixXf::Random(g, g);
  Eigen::MatrixXf C(g, g);
  const double gemm_ms = MedianMs(int(reps), [&] {
    sgemm_("N", "N", &g, &g, &g, &one, A.data(), &g, B.data(), &g, &zero, C.data(), &g);
  });
  const double peak = 2.0 * g * g * g / (gemm_ms * 1e6);

  const int T = a.window, N = a.max_refs, D = a.image_dim;
  Rng rng(3);
  std::printf(
      "## V2T-ICON forward, one window T=%d N=%d (hidden %d, %d+%d layers, %d heads, %d "
      "rounds), %lld thread(s)\n\n",
      T, N, a.hidden, a.ref_layers, a.temp_layers, a.heads, a.rounds, (long long)threads);
  std::printf("GEMM peak (OpenBLAS sgemm 1024^3, median): %.1f GFLOP/s\n\n", peak);
  const std::string kernel = linalg::ActiveKernelSet();
  std::printf("Engine kernels on this CPU: %s\n\n", kernel.c_str());
  std::printf(
      "| batch | engine ms (%s) | engine ms (eigen fallback) | LibTorch ms (same algorithm) | "
      "LibTorch / engine | LibTorch / engine (eigen fallback) | LibTorch literal ms (full "
      "sequence, every "
      "round) | literal / engine | engine GFLOP/s | engine %% of GEMM peak |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n",
      kernel.c_str());
  for (int batch : {1, 8}) {
    std::vector<v2t::Window> windows(static_cast<size_t>(batch));
    torch::Tensor q = torch::rand({batch, T, D}), ri = torch::rand({batch, T, N, D});
    torch::Tensor rs = torch::rand({batch, T, N, 4}) * 2 - 1;
    torch::Tensor nv = torch::full({batch, T}, N, torch::kInt64);
    for (int b = 0; b < batch; ++b) {
      v2t::Window& w = windows[size_t(b)];
      w.frames = T;
      w.slots = N;
      auto copy = [](const torch::Tensor& t, std::vector<float>* dst) {
        const torch::Tensor c = t.contiguous();
        dst->assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
      };
      copy(q[b], &w.query);
      copy(ri[b], &w.ref_image);
      copy(rs[b], &w.ref_state);
      w.num_valid.assign(size_t(T), N);
    }
    std::vector<std::vector<float>> out;
    torch::NoGradGuard no_grad;
    auto engine_with = [&](linalg::KernelSet k) {
      return [&, k] {
        linalg::SetKernelSet(k);
        (void)(*engine)->Forward(windows, &out);
        linalg::SetKernelSet(linalg::KernelSet::kAuto);
      };
    };
    const std::vector<double> ms = InterleavedMedianMs(
        int(reps), {engine_with(linalg::KernelSet::kAuto), engine_with(linalg::KernelSet::kEigen),
                    [&] { (void)net->forward(q, ri, rs, nv); },
                    [&] { (void)net->ForwardFullSequence(q, ri, rs, nv); }});
    const double engine_ms = ms[0], eigen_ms = ms[1], torch_ms = ms[2], literal_ms = ms[3];
    const double gflops = batch * WindowFlops(a, T, N) / (engine_ms * 1e6);
    std::printf("| %d | %.2f | %.2f | %.2f | %.2fx | %.2fx | %.2f | %.2fx | %.1f | %.0f%% |\n",
                batch, engine_ms, eigen_ms, torch_ms, torch_ms / engine_ms, torch_ms / eigen_ms,
                literal_ms, literal_ms / engine_ms, gflops, 100.0 * gflops / peak);
  }
  return 0;
}
