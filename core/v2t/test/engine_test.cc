#include "core/v2t/engine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/base/file_util.h"
#include "core/base/sha256.h"
#include "core/testing/test_tmp.h"
#include "core/testing/v2t_test_util.h"
#include "core/v2t/model.h"

namespace vicx::v2t {
namespace {

using testing::RandomTensors;
using testing::WriteModelDir;

using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Fixtures

// The shared tiny architecture on 12-D image vectors, with windows short enough for the
// literal double-precision forward.
Architecture TinyArch() {
  Architecture a = testing::TinyArch(12);
  a.window = 8;
  return a;
}

ModelMeta TinyMeta(const Architecture& a = TinyArch()) {
  ModelMeta m;
  m.arch = a;
  m.encoder_id = "silhouette/v1[grid=2]{}";
  m.layout = {2, 2, 2, a.image_dim - 8};
  m.bounds.lo = {-0.5f, -0.25f, 0.0f, 0.0f};
  m.bounds.hi = {0.5f, 0.75f, 1.5f, 1.0f};
  m.training_json = R"({"preset":"cpu","steps":3,"tasks":["reach"]})";
  m.git_revision = "abc123";
  m.weights_sha256 = std::string(64, '0');
  return m;
}

// Random weights of the right shapes: LayerNorm gains near 1, the rest small and uniform.
// A window with random inputs; slots past num_valid hold large garbage the model must ignore.
Window RandomWindow(const Architecture& a, int frames, int slots, const std::vector<int>& valid,
                    uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Window w;
  w.frames = frames;
  w.slots = slots;
  w.num_valid = valid;
  w.query.resize(size_t(frames) * a.image_dim);
  for (float& v : w.query) v = u(rng);
  w.ref_image.resize(size_t(frames) * slots * a.image_dim);
  w.ref_state.resize(size_t(frames) * slots * kStateDim);
  for (int t = 0; t < frames; ++t) {
    for (int j = 0; j < slots; ++j) {
      const float scale = j < valid[size_t(t)] ? 1.0f : 5.0f;
      const size_t s = size_t(t) * slots + j;
      for (int i = 0; i < a.image_dim; ++i) w.ref_image[s * a.image_dim + i] = scale * u(rng);
      for (int i = 0; i < kStateDim; ++i) w.ref_state[s * kStateDim + i] = scale * u(rng);
    }
  }
  return w;
}

bool Contains(const absl::Status& st, const std::string& needle) {
  return std::string(st.message()).find(needle) != std::string::npos;
}

// ---------------------------------------------------------------------------------------------
// The naive reference: the doc's network written as plainly as possible, in double. Every
// round recomputes the full (N+1)-token sequence of every frame with the explicit mask, so it
// shares nothing with the engine's reference K/V caching.

using Vd = std::vector<double>;

class Naive {
 public:
  Naive(const Architecture& a, const std::vector<NamedTensor>& tensors) : a_(a) {
    for (const NamedTensor& t : tensors) t_[t.name] = &t;
  }

  // Normalised states [frames x 4].
  std::vector<double> Run(const Window& w) const {
    const int T = w.frames, N = w.slots, D = a_.image_dim;
    std::vector<Vd> eq(T);
    std::vector<std::vector<Vd>> er(T, std::vector<Vd>(N));
    for (int t = 0; t < T; ++t) {
      eq[t] = Lin("query_proj", Slice(w.query, size_t(t) * D, D));
      for (int j = 0; j < N; ++j) {
        const size_t s = size_t(t) * N + j;
        const Vd img = Lin("ref_proj", Slice(w.ref_image, s * D, D));
        const Vd st = Lin("state_proj", Slice(w.ref_state, s * kStateDim, kStateDim));
        er[t][j].resize(img.size());
        for (size_t i = 0; i < img.size(); ++i) er[t][j][i] = img[i] + st[i];
      }
    }
    std::vector<Vd> q = eq, z(T);
    for (int k = 0; k < a_.rounds; ++k) {
      std::vector<Vd> h(T);
      for (int t = 0; t < T; ++t) {
        std::vector<Vd> seq = {q[t]};
        std::vector<int> pos = {0};
        for (int j = 0; j < N; ++j) {
          seq.push_back(er[t][j]);
          pos.push_back(j + 1);
        }
        const int n = w.num_valid[t];
        // The doc's mask, literally.
        auto allowed = [n](int i, int m) {
          const bool m_valid_ref = m >= 1 && m <= n;
          return m == i || (m_valid_ref && i >= 1) || (m_valid_ref && i == 0);
        };
        for (int l = 0; l < a_.ref_layers; ++l) {
          seq = BlockForward("ref_blocks." + std::to_string(l) + ".", seq, pos, allowed);
        }
        h[t] = LN("ref_norm", seq[0]);
      }
      std::vector<int> tpos(T);
      for (int t = 0; t < T; ++t) tpos[t] = t;
      std::vector<Vd> seq = h;
      for (int l = 0; l < a_.temp_layers; ++l) {
        seq = BlockForward("temp_blocks." + std::to_string(l) + ".", seq, tpos,
                           [](int, int) { return true; });
      }
      for (int t = 0; t < T; ++t) z[t] = LN("temp_norm", seq[t]);
      if (k + 1 < a_.rounds) {
        for (int t = 0; t < T; ++t) {
          Vd cat = eq[t];
          cat.insert(cat.end(), z[t].begin(), z[t].end());
          q[t] = Lin("fuse", cat);
        }
      }
    }
    std::vector<double> out;
    for (int t = 0; t < T; ++t) {
      const Vd s = Lin("decoder", z[t]);
      out.insert(out.end(), s.begin(), s.end());
    }
    return out;
  }

  static void Rope(double* v, int hd, int pos, double base) {
    for (int i = 0; i < hd / 2; ++i) {
      const double theta = pos * std::pow(base, -2.0 * i / hd);
      const double a = v[i], b = v[i + hd / 2];
      v[i] = a * std::cos(theta) - b * std::sin(theta);
      v[i + hd / 2] = a * std::sin(theta) + b * std::cos(theta);
    }
  }

 private:
  static Vd Slice(const std::vector<float>& v, size_t at, int n) {
    return Vd(v.begin() + static_cast<std::ptrdiff_t>(at),
              v.begin() + static_cast<std::ptrdiff_t>(at + size_t(n)));
  }

  const NamedTensor& T(const std::string& n) const { return *t_.at(n); }

  Vd Lin(const std::string& p, const Vd& x) const {
    const NamedTensor& w = T(p + ".weight");
    const NamedTensor& b = T(p + ".bias");
    const size_t out = size_t(w.shape[0]), in = size_t(w.shape[1]);
    EXPECT_EQ(x.size(), in) << p;
    Vd y(out);
    for (size_t o = 0; o < out; ++o) {
      double s = b.data[o];
      for (size_t i = 0; i < in; ++i) s += double(w.data[o * in + i]) * x[i];
      y[o] = s;
    }
    return y;
  }

  Vd LN(const std::string& p, const Vd& x) const {
    const NamedTensor& w = T(p + ".weight");
    const NamedTensor& b = T(p + ".bias");
    double mean = 0, var = 0;
    for (double v : x) mean += v;
    mean /= double(x.size());
    for (double v : x) var += (v - mean) * (v - mean);
    var /= double(x.size());
    Vd y(x.size());
    for (size_t i = 0; i < x.size(); ++i) {
      y[i] = (x[i] - mean) / std::sqrt(var + a_.ln_eps) * w.data[i] + b.data[i];
    }
    return y;
  }

  template <typename Mask>
  std::vector<Vd> BlockForward(const std::string& p, const std::vector<Vd>& x,
                               const std::vector<int>& pos, Mask allowed) const {
    const int S = int(x.size()), d = a_.hidden, H = a_.heads, hd = d / H;
    std::vector<Vd> Q(S), K(S), V(S);
    for (int i = 0; i < S; ++i) {
      const Vd qkv = Lin(p + "attn.qkv", LN(p + "ln1", x[i]));
      Q[i] = Vd(qkv.begin(), qkv.begin() + d);
      K[i] = Vd(qkv.begin() + d, qkv.begin() + 2 * d);
      V[i] = Vd(qkv.begin() + 2 * d, qkv.end());
      for (int h = 0; h < H; ++h) {
        Rope(Q[i].data() + h * hd, hd, pos[i], a_.rope_base);
        Rope(K[i].data() + h * hd, hd, pos[i], a_.rope_base);
      }
    }
    std::vector<Vd> y = x;
    for (int i = 0; i < S; ++i) {
      Vd cat(d, 0.0);
      for (int h = 0; h < H; ++h) {
        std::vector<double> s(S, -INFINITY);
        double mx = -INFINITY;
        for (int m = 0; m < S; ++m) {
          if (!allowed(i, m)) continue;  // -inf: never computed, so garbage cannot leak
          double dot = 0;
          for (int c = 0; c < hd; ++c) dot += Q[i][h * hd + c] * K[m][h * hd + c];
          s[m] = dot / std::sqrt(double(hd));
          mx = std::max(mx, s[m]);
        }
        double sum = 0;
        for (int m = 0; m < S; ++m) {
          s[m] = allowed(i, m) ? std::exp(s[m] - mx) : 0.0;
          sum += s[m];
        }
        for (int m = 0; m < S; ++m) {
          if (s[m] == 0.0) continue;
          for (int c = 0; c < hd; ++c) cat[h * hd + c] += s[m] / sum * V[m][h * hd + c];
        }
      }
      const Vd o = Lin(p + "attn.out", cat);
      for (int c = 0; c < d; ++c) y[i][c] += o[c];
      Vd f = Lin(p + "mlp.fc1", LN(p + "ln2", y[i]));
      for (double& v : f) v = 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0)));
      const Vd g = Lin(p + "mlp.fc2", f);
      for (int c = 0; c < d; ++c) y[i][c] += g[c];
    }
    return y;
  }

  Architecture a_;
  std::map<std::string, const NamedTensor*> t_;
};

void ExpectMatchesNaive(const Architecture& a, const std::vector<Window>& windows, uint32_t seed) {
  const auto tensors = RandomTensors(a, seed);
  auto engine = Engine::FromTensors(TinyMeta(a), tensors);
  ASSERT_TRUE(engine.ok()) << engine.status();
  std::vector<std::vector<float>> out;
  ASSERT_TRUE((*engine)->Forward(windows, &out).ok());
  ASSERT_EQ(out.size(), windows.size());
  const Naive naive(a, tensors);
  for (size_t i = 0; i < windows.size(); ++i) {
    const std::vector<double> want = naive.Run(windows[i]);
    ASSERT_EQ(out[i].size(), want.size());
    double max_abs = 0;
    for (size_t k = 0; k < want.size(); ++k) {
      EXPECT_NEAR(out[i][k], want[k], 1e-5) << "window " << i << " value " << k;
      max_abs = std::max(max_abs, std::abs(want[k]));
    }
    EXPECT_GT(max_abs, 0.05) << "outputs suspiciously small for a meaningful comparison";
  }
}

// ---------------------------------------------------------------------------------------------
// Engine against the naive reference

TEST(V2tEngine, MatchesNaiveReferenceWithMixedValidRefs) {
  const Architecture a = TinyArch();
  ExpectMatchesNaive(a, {RandomWindow(a, 6, 5, {0, 2, 5, 5, 2, 0}, 11)}, 1);
}

TEST(V2tEngine, MatchesNaiveReferenceWithoutRefs) {
  const Architecture a = TinyArch();
  ExpectMatchesNaive(a, {RandomWindow(a, 5, 0, {0, 0, 0, 0, 0}, 12)}, 2);
}

TEST(V2tEngine, MatchesNaiveReferenceDeeper) {
  Architecture a = TinyArch();
  a.ref_layers = 3;
  a.temp_layers = 2;
  a.rounds = 3;
  a.heads = 4;  // head_dim 4
  a.max_refs = 4;
  ExpectMatchesNaive(a, {RandomWindow(a, 8, 4, {4, 3, 1, 0, 4, 2, 4, 1}, 13)}, 3);
}

TEST(V2tEngine, BatchEqualsWindowsRunAlone) {
  const Architecture a = TinyArch();
  auto engine = Engine::FromTensors(TinyMeta(a), RandomTensors(a, 4));
  ASSERT_TRUE(engine.ok()) << engine.status();
  const std::vector<Window> batch = {RandomWindow(a, 8, 5, {5, 4, 3, 2, 1, 0, 5, 5}, 21),
                                     RandomWindow(a, 3, 0, {0, 0, 0}, 22),
                                     RandomWindow(a, 1, 2, {2}, 23)};
  std::vector<std::vector<float>> together;
  ASSERT_TRUE((*engine)->Forward(batch, &together).ok());
  ASSERT_EQ(together.size(), 3u);
  for (size_t i = 0; i < batch.size(); ++i) {
    std::vector<std::vector<float>> alone;
    ASSERT_TRUE((*engine)->Forward({batch[i]}, &alone).ok());
    ASSERT_EQ(alone.size(), 1u);
    ASSERT_EQ(alone[0].size(), size_t(batch[i].frames) * kStateDim);
    ASSERT_EQ(together[i].size(), alone[0].size());
    for (size_t k = 0; k < alone[0].size(); ++k) {
      EXPECT_NEAR(together[i][k], alone[0][k], 1e-6) << "window " << i << " value " << k;
    }
  }
  std::vector<std::vector<float>> none = {{1.0f}};
  ASSERT_TRUE((*engine)->Forward({}, &none).ok());
  EXPECT_TRUE(none.empty());
}

TEST(V2tEngine, IgnoresWhatInvalidSlotsHold) {
  const Architecture a = TinyArch();
  auto engine = Engine::FromTensors(TinyMeta(a), RandomTensors(a, 5));
  ASSERT_TRUE(engine.ok()) << engine.status();
  const Window w = RandomWindow(a, 4, 5, {1, 0, 5, 3}, 31);
  Window poisoned = w;
  for (int t = 0; t < w.frames; ++t) {
    for (int j = w.num_valid[t]; j < w.slots; ++j) {
      const size_t s = size_t(t) * w.slots + j;
      for (int i = 0; i < a.image_dim; ++i) poisoned.ref_image[s * a.image_dim + i] = NAN;
      for (int i = 0; i < kStateDim; ++i) poisoned.ref_state[s * kStateDim + i] = INFINITY;
    }
  }
  std::vector<std::vector<float>> x, y;
  ASSERT_TRUE((*engine)->Forward({w}, &x).ok());
  ASSERT_TRUE((*engine)->Forward({poisoned}, &y).ok());
  EXPECT_EQ(x, y);
}

TEST(V2tEngine, ConstForwardIsThreadCompatible) {
  const Architecture a = TinyArch();
  auto engine = Engine::FromTensors(TinyMeta(a), RandomTensors(a, 6));
  ASSERT_TRUE(engine.ok()) << engine.status();
  const std::vector<Window> batch = {RandomWindow(a, 7, 3, {3, 2, 1, 0, 3, 3, 1}, 41),
                                     RandomWindow(a, 2, 1, {1, 0}, 42)};
  std::vector<std::vector<float>> want;
  ASSERT_TRUE((*engine)->Forward(batch, &want).ok());
  std::vector<std::vector<std::vector<float>>> got(4);
  std::vector<std::thread> threads;
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([&, i] {
      for (int r = 0; r < 20; ++r) ASSERT_TRUE((*engine)->Forward(batch, &got[size_t(i)]).ok());
    });
  }
  for (auto& t : threads) t.join();
  for (const auto& g : got) {
    ASSERT_EQ(g.size(), want.size());
    for (size_t i = 0; i < want.size(); ++i) {
      for (size_t k = 0; k < want[i].size(); ++k) EXPECT_NEAR(g[i][k], want[i][k], 1e-6);
    }
  }
}

TEST(V2tEngine, ForwardValidatesWindows) {
  const Architecture a = TinyArch();
  auto engine = Engine::FromTensors(TinyMeta(a), RandomTensors(a, 7));
  ASSERT_TRUE(engine.ok()) << engine.status();
  const Window good = RandomWindow(a, 3, 2, {2, 1, 0}, 51);
  std::vector<std::vector<float>> out;
  EXPECT_FALSE((*engine)->Forward({good}, nullptr).ok());
  auto check = [&](auto mutate, const std::string& needle) {
    Window bad = good;
    mutate(&bad);
    const absl::Status st = (*engine)->Forward({good, bad}, &out);
    EXPECT_FALSE(st.ok()) << needle;
    EXPECT_TRUE(Contains(st, "window 1")) << st;
    EXPECT_TRUE(Contains(st, needle)) << st;
  };
  check([](Window* w) { w->frames = 0; }, "'frames'");
  check([&](Window* w) { *w = RandomWindow(a, 9, 2, std::vector<int>(9, 1), 1); }, "'frames'");
  check([&](Window* w) { *w = RandomWindow(a, 2, 6, {6, 6}, 1); }, "'slots'");
  check([](Window* w) { w->slots = -1; }, "'slots'");
  check([](Window* w) { w->query.pop_back(); }, "'query'");
  check([](Window* w) { w->ref_image.push_back(0); }, "'ref_image'");
  check([](Window* w) { w->ref_state.clear(); }, "'ref_state'");
  check([](Window* w) { w->num_valid.pop_back(); }, "'num_valid'");
  check([](Window* w) { w->num_valid[2] = 3; }, "'num_valid'[2]");
  check([](Window* w) { w->num_valid[0] = -1; }, "'num_valid'[0]");
  // Any length 1..window and any slot count 0..max_refs runs.
  for (int t : {1, a.window}) {
    for (int n : {0, a.max_refs}) {
      EXPECT_TRUE((*engine)
                      ->Forward({RandomWindow(a, t, n, std::vector<int>(size_t(t), n), 2)}, &out)
                      .ok());
    }
  }
}

// ---------------------------------------------------------------------------------------------
// RoPE

TEST(V2tRope, DotProductDependsOnlyOnPositionDifference) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const int hd = 8;
  std::vector<float> q(hd), k(hd);
  for (float& v : q) v = u(rng);
  for (float& v : k) v = u(rng);
  auto dot_at = [&](int pq, int pk) {
    std::vector<float> a = q, b = k;
    RopeRotate(a.data(), hd, pq, 10000.0);
    RopeRotate(b.data(), hd, pk, 10000.0);
    double s = 0;
    for (int i = 0; i < hd; ++i) s += double(a[i]) * b[i];
    return s;
  };
  for (int delta : {0, 1, 3, 7, -2}) {
    const double ref = dot_at(10, 10 + delta);
    for (int p : {0, 2, 5, 24, 40}) {
      if (p + delta < 0) continue;
      EXPECT_NEAR(dot_at(p, p + delta), ref, 1e-5) << "p " << p << " delta " << delta;
    }
  }
  // Different differences give different dot products (the rotation is not trivial).
  EXPECT_GT(std::abs(dot_at(0, 1) - dot_at(0, 4)), 1e-3);
  // Position 0 is the identity; other positions match the doc's formula in double.
  std::vector<float> v = q;
  RopeRotate(v.data(), hd, 0, 10000.0);
  EXPECT_EQ(v, q);
  for (int p : {1, 3, 17}) {
    std::vector<float> f = q;
    std::vector<double> d(q.begin(), q.end());
    RopeRotate(f.data(), hd, p, 10000.0);
    Naive::Rope(d.data(), hd, p, 10000.0);
    for (int i = 0; i < hd; ++i) EXPECT_NEAR(f[i], d[i], 1e-6);
    double n0 = 0, n1 = 0;  // a rotation keeps the norm
    for (int i = 0; i < hd; ++i) {
      n0 += double(q[i]) * q[i];
      n1 += double(f[i]) * f[i];
    }
    EXPECT_NEAR(n0, n1, 1e-5);
  }
}

// ---------------------------------------------------------------------------------------------
// Windows of long videos

TEST(V2tWindows, SpansCoverTheVideo) {
  EXPECT_TRUE(WindowSpans(0, 25, 5).empty());
  EXPECT_TRUE(WindowSpans(10, 0, 5).empty());
  EXPECT_EQ(WindowSpans(10, 25, 5), (std::vector<std::pair<int, int>>{{0, 10}}));
  EXPECT_EQ(WindowSpans(25, 25, 5), (std::vector<std::pair<int, int>>{{0, 25}}));
  EXPECT_EQ(WindowSpans(26, 25, 5), (std::vector<std::pair<int, int>>{{0, 25}, {1, 25}}));
  EXPECT_EQ(WindowSpans(100, 25, 5),
            (std::vector<std::pair<int, int>>{{0, 25}, {20, 25}, {40, 25}, {60, 25}, {75, 25}}));
  EXPECT_EQ(WindowSpans(65, 25, 5),
            (std::vector<std::pair<int, int>>{{0, 25}, {20, 25}, {40, 25}}));
  for (int n = 1; n < 120; ++n) {
    for (int window : {1, 4, 25}) {
      for (int overlap : {-3, 0, 1, 5, 24, 30}) {
        const auto spans = WindowSpans(n, window, overlap);
        ASSERT_FALSE(spans.empty());
        std::vector<int> cover(size_t(n), 0);
        for (size_t i = 0; i < spans.size(); ++i) {
          const auto [s, len] = spans[i];
          EXPECT_EQ(len, std::min(n, window));
          ASSERT_GE(s, 0);
          ASSERT_LE(s + len, n);
          if (i > 0) {
            EXPECT_GT(s, spans[i - 1].first);
          }
          for (int f = s; f < s + len; ++f) ++cover[size_t(f)];
        }
        EXPECT_EQ(spans.back().first + spans.back().second, n);
        for (int f = 0; f < n; ++f) EXPECT_GE(cover[size_t(f)], 1) << n << " " << f;
      }
    }
  }
}

TEST(V2tWindows, BlendRampsLinearlyAcrossOverlap) {
  const std::vector<std::pair<int, int>> spans = {{0, 25}, {20, 25}};
  const std::vector<std::vector<float>> outs = {std::vector<float>(25 * 4, 0.0f),
                                                std::vector<float>(25 * 4, 1.0f)};
  const std::vector<float> b = BlendWindows(45, spans, outs);
  ASSERT_EQ(b.size(), 45u * 4);
  for (int f = 0; f < 45; ++f) {
    const float want = f < 20 ? 0.0f : f >= 25 ? 1.0f : float(f - 20 + 1) / 6.0f;
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(b[size_t(f) * 4 + c], want, 1e-6) << f;
  }
}

TEST(V2tWindows, BlendedConstantsStayConstant) {
  for (int n : {1, 7, 25, 26, 44, 100, 137}) {
    for (int overlap : {0, 1, 5, 12, 20}) {
      const auto spans = WindowSpans(n, 25, overlap);
      std::vector<std::vector<float>> ones, consts;
      for (const auto& [s, len] : spans) {
        ones.push_back(std::vector<float>(size_t(len) * 4, 1.0f));
        std::vector<float> c(size_t(len) * 4);
        for (int t = 0; t < len; ++t) {
          for (int k = 0; k < 4; ++k) c[size_t(t) * 4 + k] = 0.5f * float(k) - 0.3f;
        }
        consts.push_back(c);
      }
      const auto w = BlendWindows(n, spans, ones);  // the weights' sum at every frame
      const auto b = BlendWindows(n, spans, consts);
      ASSERT_EQ(b.size(), size_t(n) * 4);
      for (int f = 0; f < n; ++f) {
        for (int k = 0; k < 4; ++k) {
          EXPECT_NEAR(w[size_t(f) * 4 + k], 1.0f, 1e-6);
          EXPECT_NEAR(b[size_t(f) * 4 + k], 0.5f * float(k) - 0.3f, 1e-6);
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// model.json

TEST(V2tModel, JsonRoundTrip) {
  const std::string path = JoinPath(testing::ScratchDir(), "model.json");
  ModelMeta m = TinyMeta();
  m.arch.rope_base = 500.0;
  m.arch.ln_eps = 1e-6;
  m.weights_size = 12345;
  m.weights_sha256 = Sha256Hex("x");
  m.bounds.lo = {-0.123456789f, 1e-7f, 0.3f, -2.5f};
  ASSERT_TRUE(WriteModelJson(path, m).ok());
  auto r = ReadModelJson(path);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->arch.hidden, 16);
  EXPECT_EQ(r->arch.heads, 2);
  EXPECT_EQ(r->arch.ref_layers, 1);
  EXPECT_EQ(r->arch.temp_layers, 1);
  EXPECT_EQ(r->arch.rounds, 2);
  EXPECT_EQ(r->arch.mlp_ratio, 2);
  EXPECT_EQ(r->arch.window, 8);
  EXPECT_EQ(r->arch.max_refs, 5);
  EXPECT_EQ(r->arch.image_dim, 12);
  EXPECT_EQ(r->arch.state_dim, 4);
  EXPECT_EQ(r->arch.rope_base, 500.0);
  EXPECT_EQ(r->arch.ln_eps, 1e-6);
  EXPECT_EQ(r->arch.decoder_anchor, DecoderAnchor::kNone);
  EXPECT_EQ(r->encoder_id, m.encoder_id);
  EXPECT_EQ(r->layout.grid_h, 2);
  EXPECT_EQ(r->layout.grid_w, 2);
  EXPECT_EQ(r->layout.patch_dim, 2);
  EXPECT_EQ(r->layout.global_dim, 4);
  EXPECT_EQ(r->bounds.lo, m.bounds.lo);
  EXPECT_EQ(r->bounds.hi, m.bounds.hi);
  EXPECT_EQ(json::parse(r->training_json), json::parse(m.training_json));
  EXPECT_EQ(r->git_revision, "abc123");
  EXPECT_EQ(r->weights_file, "model.safetensors");
  EXPECT_EQ(r->weights_size, 12345u);
  EXPECT_EQ(r->weights_sha256, m.weights_sha256);
  // The file is the doc's layout.
  const json j = json::parse(*ReadFile(path));
  EXPECT_EQ(j["format"], "vicx-v2t-icon");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["state_bounds"]["percentiles"], json::parse("[1, 99]"));
  EXPECT_EQ(j["training"]["steps"], 3);

  // The anchor round-trips, and a model.json from before it existed reads as "none".
  m.arch.decoder_anchor = DecoderAnchor::kRefMean;
  ASSERT_TRUE(WriteModelJson(path, m).ok());
  EXPECT_EQ(ReadModelJson(path)->arch.decoder_anchor, DecoderAnchor::kRefMean);
  json old = json::parse(*ReadFile(path));
  old["architecture"].erase("decoder_anchor");
  ASSERT_TRUE(WriteFileAtomic(path, old.dump()).ok());
  EXPECT_EQ(ReadModelJson(path)->arch.decoder_anchor, DecoderAnchor::kNone);
  m.arch.decoder_anchor = DecoderAnchor::kNone;

  // Empty training text is written as {}.
  m.training_json = "";
  ASSERT_TRUE(WriteModelJson(path, m).ok());
  EXPECT_EQ(ReadModelJson(path)->training_json, "{}");
}

TEST(V2tModel, WriteRejectsInvalidMeta) {
  const std::string path = JoinPath(testing::ScratchDir(), "model.json");
  ModelMeta m = TinyMeta();
  m.arch.heads = 3;
  EXPECT_FALSE(WriteModelJson(path, m).ok());
  m = TinyMeta();
  m.layout.global_dim = 5;
  EXPECT_FALSE(WriteModelJson(path, m).ok());
  m = TinyMeta();
  m.weights_sha256 = "abc";
  EXPECT_FALSE(WriteModelJson(path, m).ok());
  m = TinyMeta();
  m.training_json = "[1]";
  EXPECT_FALSE(WriteModelJson(path, m).ok());
  m = TinyMeta();
  m.bounds.hi[2] = m.bounds.lo[2];
  EXPECT_FALSE(WriteModelJson(path, m).ok());
  EXPECT_FALSE(PathExists(path));
}

TEST(V2tModel, ReadRejectsBadFields) {
  const std::string dir = testing::ScratchDir();
  const std::string good_path = JoinPath(dir, "good.json");
  ASSERT_TRUE(WriteModelJson(good_path, TinyMeta()).ok());
  const json good = json::parse(*ReadFile(good_path));
  struct Case {
    std::function<void(json*)> mutate;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {[](json* j) { (*j)["format"] = "other"; }, "'format'"},
      {[](json* j) { (*j)["version"] = 2; }, "version"},
      {[](json* j) { j->erase("architecture"); }, "'architecture' is missing"},
      {[](json* j) { (*j)["architecture"].erase("rounds"); }, "'architecture.rounds' is missing"},
      {[](json* j) { (*j)["architecture"]["window"] = "8"; },
       "'architecture.window' is not an integer"},
      {[](json* j) { (*j)["architecture"]["heads"] = 3; }, "multiple of heads"},
      {[](json* j) {
         (*j)["architecture"]["hidden"] = 24;
         (*j)["architecture"]["heads"] = 8;
       },
       "head_dim"},
      {[](json* j) { (*j)["architecture"]["state_dim"] = 3; }, "state_dim"},
      {[](json* j) { (*j)["architecture"]["ln_eps"] = -1.0; }, "ln_eps"},
      {[](json* j) { (*j)["architecture"]["rope_base"] = "big"; }, "rope_base"},
      {[](json* j) { (*j)["architecture"]["max_refs"] = -1; }, "max_refs"},
      {[](json* j) { (*j)["architecture"]["decoder_anchor"] = "ref_median"; }, "decoder_anchor"},
      {[](json* j) { (*j)["architecture"]["decoder_anchor"] = 1; }, "decoder_anchor"},
      {[](json* j) { (*j)["architecture"]["hidden"] = 1e30; }, "hidden"},
      {[](json* j) { (*j)["encoder"] = ""; }, "'encoder'"},
      {[](json* j) { (*j)["encoder"] = 5; }, "'encoder'"},
      {[](json* j) { (*j)["image_layout"]["global_dim"] = 5; }, "disagrees with architecture"},
      {[](json* j) { (*j)["image_layout"].erase("grid_w"); }, "image_layout.grid_w"},
      {[](json* j) { (*j)["state_bounds"]["lo"] = json::parse("[0, 0, 0]"); }, "'state_bounds.lo'"},
      {[](json* j) { (*j)["state_bounds"]["hi"][0] = -2.0; }, "state_bounds dimension 0"},
      {[](json* j) { (*j)["state_bounds"]["hi"][1] = "x"; }, "'state_bounds.hi'"},
      {[](json* j) { (*j)["state_bounds"]["percentiles"] = json::parse("[99, 1]"); },
       "percentiles"},
      {[](json* j) { (*j)["weights"]["sha256"] = "xyz"; }, "'weights.sha256'"},
      {[](json* j) { (*j)["weights"]["file"] = "../model.safetensors"; }, "'weights.file'"},
      {[](json* j) { (*j)["weights"]["size"] = -1; }, "'weights.size'"},
      {[](json* j) { (*j)["training"] = "x"; }, "'training'"},
      {[](json* j) { j->erase("git_revision"); }, "'git_revision'"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    json j = good;
    cases[i].mutate(&j);
    const std::string path = JoinPath(dir, "bad" + std::to_string(i) + ".json");
    ASSERT_TRUE(WriteFileAtomic(path, j.dump()).ok());
    auto r = ReadModelJson(path);
    ASSERT_FALSE(r.ok()) << "case " << i << " (" << cases[i].needle << ") accepted";
    EXPECT_TRUE(Contains(r.status(), cases[i].needle)) << "case " << i << ": " << r.status();
    EXPECT_TRUE(Contains(r.status(), path)) << r.status();
  }
  // A model.json from before calibration.json held the gate and the head: refused, saying how
  // to convert it.
  for (const char* moved : {"context_gate", "gripper_head"}) {
    json j = good;
    j[moved] = json::object();
    const std::string path = JoinPath(dir, std::string(moved) + ".json");
    ASSERT_TRUE(WriteFileAtomic(path, j.dump()).ok());
    auto r = ReadModelJson(path);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition) << r.status();
    EXPECT_TRUE(Contains(r.status(), moved)) << r.status();
    EXPECT_TRUE(Contains(r.status(), "vicx model upgrade")) << r.status();
  }
  const std::string junk = JoinPath(dir, "junk.json");
  ASSERT_TRUE(WriteFileAtomic(junk, "{not json").ok());
  EXPECT_TRUE(Contains(ReadModelJson(junk).status(), "not a valid JSON object"));
  EXPECT_FALSE(ReadModelJson(JoinPath(dir, "missing.json")).ok());
}

TEST(V2tModel, ExpectedTensorsFollowTheDocTable) {
  Architecture a = TinyArch();
  a.ref_layers = 2;
  a.temp_layers = 3;
  const auto t = ExpectedTensors(a);
  EXPECT_EQ(t.size(), 14u + 12u * 5);
  EXPECT_TRUE(std::is_sorted(t.begin(), t.end()));
  const std::map<std::string, std::vector<int64_t>> m(t.begin(), t.end());
  EXPECT_EQ(m.size(), t.size());
  EXPECT_EQ(m.at("query_proj.weight"), (std::vector<int64_t>{16, 12}));
  EXPECT_EQ(m.at("ref_proj.weight"), (std::vector<int64_t>{16, 12}));
  EXPECT_EQ(m.at("state_proj.weight"), (std::vector<int64_t>{16, 4}));
  EXPECT_EQ(m.at("ref_blocks.1.attn.qkv.weight"), (std::vector<int64_t>{48, 16}));
  EXPECT_EQ(m.at("temp_blocks.2.attn.qkv.bias"), (std::vector<int64_t>{48}));
  EXPECT_EQ(m.at("temp_blocks.0.attn.out.weight"), (std::vector<int64_t>{16, 16}));
  EXPECT_EQ(m.at("ref_blocks.0.mlp.fc1.weight"), (std::vector<int64_t>{32, 16}));
  EXPECT_EQ(m.at("ref_blocks.0.mlp.fc1.bias"), (std::vector<int64_t>{32}));
  EXPECT_EQ(m.at("ref_blocks.0.mlp.fc2.weight"), (std::vector<int64_t>{16, 32}));
  EXPECT_EQ(m.at("ref_blocks.1.ln2.bias"), (std::vector<int64_t>{16}));
  EXPECT_EQ(m.at("fuse.weight"), (std::vector<int64_t>{16, 32}));
  EXPECT_EQ(m.at("decoder.weight"), (std::vector<int64_t>{4, 16}));
  EXPECT_EQ(m.at("decoder.bias"), (std::vector<int64_t>{4}));
  EXPECT_EQ(m.at("temp_norm.bias"), (std::vector<int64_t>{16}));
  EXPECT_EQ(m.count("ref_blocks.2.ln1.weight"), 0u);
  EXPECT_EQ(m.count("temp_blocks.2.ln1.weight"), 1u);
}

TEST(V2tModel, ArchitectureValidation) {
  EXPECT_TRUE(ValidateArchitecture(Architecture{}).ok());
  EXPECT_TRUE(ValidateArchitecture(TinyArch()).ok());
  Architecture a = TinyArch();
  a.heads = 16;  // head_dim 1
  EXPECT_TRUE(Contains(ValidateArchitecture(a), "head_dim"));
  a = TinyArch();
  a.state_dim = 7;
  EXPECT_TRUE(Contains(ValidateArchitecture(a), "state_dim"));
  a = TinyArch();
  a.window = 0;
  EXPECT_TRUE(Contains(ValidateArchitecture(a), "window"));
  a = TinyArch();
  a.rope_base = NAN;
  EXPECT_TRUE(Contains(ValidateArchitecture(a), "rope_base"));
}

TEST(V2tModel, NormalizeRoundTrip) {
  const StateBounds b = TinyMeta().bounds;
  const RobotState x = {0.1f, 0.5f, 0.2f, 0.9f};
  const auto s = NormalizeState(b, x);
  EXPECT_NEAR(s[0], 2 * (0.1f + 0.5f) / 1.0f - 1, 1e-6);
  EXPECT_NEAR(s[2], 2 * 0.2f / 1.5f - 1, 1e-6);
  const auto lo = NormalizeState(b, b.lo), hi = NormalizeState(b, b.hi);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(lo[k], -1, 1e-6);
    EXPECT_NEAR(hi[k], 1, 1e-6);
  }
  const RobotState back = DenormalizeState(b, s);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(back[k], x[k], 1e-6);
}

// ---------------------------------------------------------------------------------------------
// Loading a model directory

class V2tEngineLoad : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::ScratchDir();
    tensors_ = RandomTensors(TinyArch(), 9);
  }
  absl::Status LoadWith(const std::vector<NamedTensor>& tensors, const std::string& enc = "") {
    absl::Status st = WriteModelDir(dir_, TinyMeta(), tensors);
    if (!st.ok()) return st;
    return Engine::Load(dir_, enc).status();
  }
  std::string dir_;
  std::vector<NamedTensor> tensors_;
};

TEST_F(V2tEngineLoad, LoadsAndMatchesFromTensors) {
  ASSERT_TRUE(WriteModelDir(dir_, TinyMeta(), tensors_).ok());
  auto loaded = Engine::Load(dir_, TinyMeta().encoder_id);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ((*loaded)->meta().encoder_id, TinyMeta().encoder_id);
  EXPECT_EQ((*loaded)->meta().arch.hidden, 16);
  auto mem = Engine::FromTensors(TinyMeta(), tensors_);
  ASSERT_TRUE(mem.ok());
  const Window w = RandomWindow(TinyArch(), 5, 3, {3, 0, 1, 2, 3}, 61);
  std::vector<std::vector<float>> a, b;
  ASSERT_TRUE((*loaded)->Forward({w}, &a).ok());
  ASSERT_TRUE((*mem)->Forward({w}, &b).ok());
  EXPECT_EQ(a, b);
}

TEST_F(V2tEngineLoad, RejectsMissingTensor) {
  auto t = tensors_;
  t.erase(
      std::find_if(t.begin(), t.end(), [](const NamedTensor& x) { return x.name == "fuse.bias"; }));
  const absl::Status st = LoadWith(t);
  EXPECT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st, "missing tensor 'fuse.bias'")) << st;
}

TEST_F(V2tEngineLoad, RejectsExtraTensor) {
  auto t = tensors_;
  t.push_back({"ref_blocks.1.ln1.weight", {16}, std::vector<float>(16, 1.0f)});
  const absl::Status st = LoadWith(t);
  EXPECT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st, "unexpected tensor 'ref_blocks.1.ln1.weight'")) << st;
}

TEST_F(V2tEngineLoad, RejectsMisshapedTensor) {
  auto t = tensors_;
  for (NamedTensor& x : t) {
    if (x.name == "decoder.weight") {
      x.shape = {4, 15};
      x.data.resize(60);
    }
  }
  const absl::Status st = LoadWith(t);
  EXPECT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st, "tensor 'decoder.weight' has shape [4, 15], expected [4, 16]")) << st;
  // Same element count, transposed: still refused.
  t = tensors_;
  for (NamedTensor& x : t) {
    if (x.name == "state_proj.weight") x.shape = {4, 16};
  }
  EXPECT_TRUE(Contains(LoadWith(t), "'state_proj.weight'"));
}

TEST_F(V2tEngineLoad, RejectsWrongEncoder) {
  const absl::Status st = LoadWith(tensors_, "hog/v1[cells=8]{}");
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition) << st;
  EXPECT_TRUE(Contains(st, "hog/v1[cells=8]{}")) << st;
  EXPECT_TRUE(Contains(st, TinyMeta().encoder_id)) << st;
}

TEST_F(V2tEngineLoad, RejectsDamagedWeightsFile) {
  ASSERT_TRUE(WriteModelDir(dir_, TinyMeta(), tensors_).ok());
  const std::string path = JoinPath(dir_, "model.safetensors");
  const std::string bytes = *ReadFile(path);
  ASSERT_TRUE(WriteFileAtomic(path, bytes.substr(0, bytes.size() - 100)).ok());
  auto r = Engine::Load(dir_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_TRUE(Contains(r.status(), "bytes")) << r.status();
  std::string flipped = bytes;
  flipped[flipped.size() - 1] ^= 0x40;
  ASSERT_TRUE(WriteFileAtomic(path, flipped).ok());
  r = Engine::Load(dir_);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.status(), "sha256")) << r.status();
  ASSERT_TRUE(RemoveAll(path).ok());
  EXPECT_FALSE(Engine::Load(dir_).ok());
  EXPECT_FALSE(Engine::Load(JoinPath(dir_, "nowhere")).ok());
}

}  // namespace
}  // namespace vicx::v2t
