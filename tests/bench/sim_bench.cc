// Simulator benchmark: expert success table, env step overhead against raw mj_step, render
// time per frame (OSMesa and EGL), and `vicx collect` throughput. Prints Markdown tables.
//
//   sim_bench [--seeds 20] [--reps 5] [--collect-episodes 12] [--skip-experts]
//             [--scene-dir ../shared/metaworld-assets]
//
// With --scene-dir, every figure is also measured on Meta-World's own scenes, beside ours, and
// the expert table gains their column (the tasks they have files for).
//
// Timings are medians over --reps repetitions, measured in this run side by side (ratios are
// the comparison; absolute numbers move with machine load).
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "client/data/collect.h"
#include "core/base/flags.h"
#include "sim/env.h"
#include "sim/renderer.h"
#include "sim/task_registry.h"

using namespace vicx;
using namespace vicx::sim;
using Clock = std::chrono::steady_clock;

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Seconds(const std::function<void()>& f) {
  const auto t0 = Clock::now();
  f();
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The scene sets measured: ours, and Meta-World's when --scene-dir names them.
struct Scenes {
  const char* name;
  std::string dir;  // empty: ours
};

// With `scene_dir`, Meta-World's scene and arm (`e` is then not read).
std::unique_ptr<Env> MakeEnv(const std::string& task, Embodiment e = Embodiment::kCanonical,
                             const std::string& scene_dir = "") {
  EnvOptions o;
  o.task = task;
  o.embodiment = scene_dir.empty() ? e : Embodiment::kMetaWorld;
  o.scene_dir = scene_dir;
  auto env = Env::Create(o);
  if (!env.ok()) {
    std::fprintf(stderr, "%s: %s\n", task.c_str(), std::string(env.status().message()).c_str());
    std::exit(1);
  }
  return std::move(env).value();
}

// Median ms per frame for `frames` renders (full: RGB + segmentation + arm-only composition).
std::pair<double, double> RenderMs(GlBackend backend, int reps, int frames,
                                   const std::string& scene_dir) {
  auto env = MakeEnv("drawer-open", Embodiment::kCanonical, scene_dir);
  RenderOptions ro;
  ro.backend = backend;
  auto r = Renderer::Create(env->model(), ro);
  if (!r.ok()) {
    std::fprintf(stderr, "render (%s): %s\n", GlBackendName(backend),
                 std::string(r.status().message()).c_str());
    return {-1, -1};
  }
  env->Reset(0);
  std::vector<double> full, rgb;
  Frame f;
  Image img;
  for (int rep = 0; rep < reps; ++rep) {
    full.push_back(1e3 * Seconds([&] {
                     for (int i = 0; i < frames; ++i) {
                       env->Step(env->ExpertAction());
                       (void)(*r)->Render(env->model(), env->data(), &f);
                     }
                   }) /
                   frames);
    rgb.push_back(1e3 * Seconds([&] {
                    for (int i = 0; i < frames; ++i) {
                      env->Step(env->ExpertAction());
                      (void)(*r)->RenderRgb(env->model(), env->data(), &img);
                    }
                  }) /
                  frames);
  }
  return {Median(full), Median(rgb)};
}

// EGL and OSMesa cannot share a process (MuJoCo's GL loader binds to the first API it finds),
// so EGL is measured in a forked child before this process touches GL.
std::pair<double, double> RenderMsInChild(GlBackend backend, int reps, int frames,
                                          const std::string& scene_dir) {
  int fds[2];
  if (::pipe(fds) != 0) return {-1, -1};
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    const auto ms = RenderMs(backend, reps, frames, scene_dir);
    (void)!::write(fds[1], &ms, sizeof(ms));
    ::_exit(0);
  }
  ::close(fds[1]);
  std::pair<double, double> ms{-1, -1};
  if (::read(fds[0], &ms, sizeof(ms)) != sizeof(ms)) ms = {-1, -1};
  ::close(fds[0]);
  ::waitpid(pid, nullptr, 0);
  return ms;
}

}  // namespace

int main(int argc, char** argv) {
  int64_t seeds = 20, reps = 5, collect_episodes = 12;
  bool skip_experts = false;
  std::string scene_dir;
  FlagSet flags("sim_bench", "Simulator benchmark (see the header of tests/bench/sim_bench.cc).");
  flags.Int("seeds", &seeds, "seeds per task and embodiment in the expert table");
  flags.Int("reps", &reps, "repetitions per timing (medians are reported)");
  flags.Int("collect-episodes", &collect_episodes, "reach episodes per collect timing");
  flags.Bool("skip-experts", &skip_experts, "skip the expert success table");
  flags.String("scene-dir", &scene_dir,
               "also measure on Meta-World's MJCF files in this directory");
  if (auto st = flags.Parse(argc - 1, argv + 1); !st.ok() || flags.help_requested()) {
    std::fputs(st.ok() ? flags.Usage().c_str() : std::string(st.message()).c_str(), stderr);
    return st.ok() ? 0 : 2;
  }

  std::vector<Scenes> scene_sets = {{"ours", ""}};
  if (!scene_dir.empty()) scene_sets.push_back({"Meta-World's", scene_dir});

  // 1. Render time, EGL first (child processes), then collect (forks), then OSMesa in-process.
  std::vector<std::pair<double, double>> egl, osmesa;
  for (const Scenes& sc : scene_sets)
    egl.push_back(RenderMsInChild(GlBackend::kEgl, int(reps), 50, sc.dir));
  const std::string tmp =
      std::filesystem::temp_directory_path() / ("vicx-sim-bench-" + std::to_string(::getpid()));
  // Every forked run first: a one-worker collect renders in this process, and OSMesa's threads
  // do not survive a later fork.
  std::vector<std::vector<std::pair<int, double>>> collect_fps(scene_sets.size());
  for (int workers : {2, 1}) {
    for (size_t k = 0; k < scene_sets.size(); ++k) {
      CollectOptions o;
      o.out_dir = tmp + "/s" + std::to_string(k) + "w" + std::to_string(workers);
      o.tasks = {{"reach", collect_episodes}};
      o.workers = workers;
      o.progress = false;
      o.scene_dir = scene_sets[k].dir;
      if (!o.scene_dir.empty()) o.embodiment = EmbodimentName(Embodiment::kMetaWorld);
      std::filesystem::remove_all(o.out_dir);
      auto sum = RunCollect(o);
      if (!sum.ok()) {
        std::fprintf(stderr, "collect: %s\n", std::string(sum.status().message()).c_str());
        return 1;
      }
      collect_fps[k].push_back({workers, sum->frames_collected / sum->seconds});
    }
  }
  std::filesystem::remove_all(tmp);
  for (const Scenes& sc : scene_sets)
    osmesa.push_back(RenderMs(GlBackend::kOsmesa, int(reps), 50, sc.dir));

  std::printf(
      "## Rendering, %dx%d, corner4, drawer-open scene (median of %lld reps x 50 frames)\n\n",
      kDefaultRenderSize, kDefaultRenderSize, (long long)reps);
  std::printf(
      "| scenes | backend | RGB + segmentation + arm-only (ms/frame) | RGB only (ms/frame) "
      "|\n|---|---|---|---|\n");
  for (size_t k = 0; k < scene_sets.size(); ++k) {
    std::printf("| %s | OSMesa | %.2f | %.2f |\n", scene_sets[k].name, osmesa[k].first,
                osmesa[k].second);
    if (egl[k].first > 0) {
      std::printf("| %s | EGL (surfaceless) | %.2f | %.2f |\n", scene_sets[k].name, egl[k].first,
                  egl[k].second);
    } else {
      std::printf("| %s | EGL | unavailable | unavailable |\n", scene_sets[k].name);
    }
  }
  std::printf("\n## vicx collect throughput (reach, %lld episodes, 224x224, arm-only PNG)\n\n",
              (long long)collect_episodes);
  std::printf("| scenes | workers | frames/s | ratio to ours |\n|---|---|---|---|\n");
  for (size_t k = 0; k < scene_sets.size(); ++k) {
    for (size_t i = 0; i < collect_fps[k].size(); ++i) {
      const auto [w, fps] = collect_fps[k][i];
      std::printf("| %s | %d | %.1f | %.2f |\n", scene_sets[k].name, w, fps,
                  fps / collect_fps[0][i].second);
    }
  }

  // 2. Env step overhead: Env::Step (clip, mocap, ctrl, 5 x mj_step, kinematics, success)
  // against 5 x mj_step on the same model, same state.
  for (const Scenes& sc : scene_sets) {
    auto env = MakeEnv("drawer-open", Embodiment::kCanonical, sc.dir);
    const int steps = 2000;
    std::vector<double> env_s, raw_s;
    for (int rep = 0; rep < reps; ++rep) {
      env->Reset(1);
      env_s.push_back(Seconds([&] {
        for (int i = 0; i < steps; ++i) env->Step({0.3, -0.2, 0.1, 0.5});
      }));
      env->Reset(1);
      const mjModel* m = env->model();
      mjData* d = env->data();
      raw_s.push_back(Seconds([&] {
        for (int i = 0; i < steps * kFrameSkip; ++i) mj_step(m, d);
      }));
    }
    const double e = Median(env_s), r = Median(raw_s);
    std::printf("\n## Env step rate (%s drawer-open scene, %d steps, median of %lld reps)\n\n",
                sc.name, steps, (long long)reps);
    std::printf("| | env steps/s | ratio |\n|---|---|---|\n");
    std::printf("| raw 5 x mj_step | %.0f | 1.00 |\n", steps / r);
    std::printf("| Env::Step | %.0f | %.2f (overhead %.0f%%) |\n", steps / e, e / r,
                100 * (e / r - 1));
  }

  // 3. Expert success table.
  if (!skip_experts) {
    std::printf(
        "\n## Scripted experts: success over %lld seeds (0..%lld) and mean steps to success\n\n",
        (long long)seeds, (long long)seeds - 1);
    const bool mw = !scene_dir.empty();
    std::printf("| task | canonical | industrial | mean steps |%s\n|---|---|---|---|%s\n",
                mw ? " Meta-World's scenes | their mean steps |" : "", mw ? "---|---|" : "");
    int total_ok = 0, total = 0, mw_ok = 0, mw_total = 0;
    const std::vector<std::string> theirs = MetaWorldTaskNames();
    for (const std::string& task : AllTaskNames()) {
      int ok[3] = {0, 0, 0};
      double steps = 0, mw_steps = 0;
      const bool has_mw = mw && std::find(theirs.begin(), theirs.end(), task) != theirs.end();
      for (int e = 0; e < (has_mw ? 3 : 2); ++e) {
        auto env = e == 2   ? MakeEnv(task, Embodiment::kCanonical, scene_dir)
                   : e == 0 ? MakeEnv(task, Embodiment::kCanonical)
                            : MakeEnv(task, Embodiment::kIndustrial);
        for (int64_t s = 0; s < seeds; ++s) {
          env->Reset(uint64_t(s));
          StepResult r;
          do {
            r = env->Step(env->ExpertAction());
          } while (!r.success && !r.truncated);
          ok[e] += r.success;
          if (r.success && e == 0) steps += r.step;
          if (r.success && e == 2) mw_steps += r.step;
        }
      }
      total_ok += ok[0] + ok[1];
      total += 2 * int(seeds);
      mw_ok += ok[2];
      mw_total += has_mw ? int(seeds) : 0;
      std::printf("| %s | %d/%lld | %d/%lld | %.1f |", task.c_str(), ok[0], (long long)seeds, ok[1],
                  (long long)seeds, ok[0] ? steps / ok[0] : 0.0);
      if (has_mw) {
        std::printf(" %d/%lld | %.1f |", ok[2], (long long)seeds, ok[2] ? mw_steps / ok[2] : 0.0);
      } else if (mw) {
        std::printf(" - | - |");
      }
      std::printf("\n");
    }
    std::printf("| **all** | | | %d/%d = %.1f%% |", total_ok, total, 100.0 * total_ok / total);
    if (mw)
      std::printf(" %d/%d = %.1f%% | |", mw_ok, mw_total, 100.0 * mw_ok / std::max(1, mw_total));
    std::printf("\n");
  }
  return 0;
}
