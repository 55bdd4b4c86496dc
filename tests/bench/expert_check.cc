// Developer tool: runs a task's scripted expert over seeds and reports success and steps.
//   expert_check --task drawer-open --seeds 20 --embodiment canonical [--strip /tmp/x.png]
// --strip writes every 10th frame of the first seed's rollout (RGB over arm-only) as one PNG.
#include <cstdio>
#include <vector>

#include "core/base/flags.h"
#include "core/image/image.h"
#include "core/image/video.h"
#include "sim/env.h"
#include "sim/renderer.h"

using namespace vicx;
using namespace vicx::sim;

int main(int argc, char** argv) {
  std::string task = "reach", emb = "canonical", strip;
  int64_t seeds = 20, first = 0;
  bool verbose = false;
  FlagSet flags("expert_check", "Runs a scripted expert over seeds.");
  flags.String("task", &task, "task name");
  flags.String("embodiment", &emb, "canonical or industrial");
  flags.Int("seeds", &seeds, "number of seeds");
  flags.Int("first-seed", &first, "first seed");
  flags.String("strip", &strip, "write a PNG strip of the first rollout here");
  flags.Bool("verbose", &verbose, "print the hand path every 10 steps");
  if (auto st = flags.Parse(argc - 1, argv + 1); !st.ok()) {
    std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
    return 2;
  }
  EnvOptions o;
  o.task = task;
  auto parsed = ParseEmbodiment(emb);
  if (!parsed.ok()) {
    std::fprintf(stderr, "%s\n", std::string(parsed.status().message()).c_str());
    return 2;
  }
  o.embodiment = *parsed;
  auto env_or = Env::Create(o);
  if (!env_or.ok()) {
    std::fprintf(stderr, "%s\n", std::string(env_or.status().message()).c_str());
    return 1;
  }
  Env& env = **env_or;
  std::unique_ptr<Renderer> renderer;
  if (!strip.empty()) {
    auto r = Renderer::Create(env.model(), RenderOptions{});
    if (!r.ok()) {
      std::fprintf(stderr, "%s\n", std::string(r.status().message()).c_str());
      return 1;
    }
    renderer = std::move(r).value();
  }
  int ok = 0;
  double steps = 0;
  for (int64_t s = first; s < first + seeds; ++s) {
    env.Reset(s);
    std::vector<Image> frames;
    StepResult r;
    int t = 0;
    do {
      if (renderer && s == first && t % 10 == 0) {
        Frame f;
        (void)renderer->Render(env.model(), env.data(), &f);
        frames.push_back(f.rgb);
        frames.push_back(f.arm_only);
      }
      if (verbose && t % 10 == 0) {
        const auto h = env.Hand();
        std::printf("    t=%3d hand %.3f %.3f %.3f grip %.2f\n", t, h[0], h[1], h[2],
                    env.State()[3]);
      }
      r = env.Step(env.ExpertAction());
      ++t;
    } while (!r.success && !r.truncated);
    const auto st = env.State();
    std::printf("seed %3lld %s steps %3d  hand %.3f %.3f %.3f grip %.2f\n", (long long)s,
                r.success ? "OK  " : "FAIL", r.step, st[0], st[1], st[2], st[3]);
    ok += r.success;
    if (r.success) steps += r.step;
    if (!frames.empty()) {
      std::vector<const Image*> ptrs;
      for (const Image& f : frames) ptrs.push_back(&f);
      (void)WritePngAtomic(strip, TileImages(ptrs, 12));
    }
  }
  std::printf("%s %s: %d/%lld success, mean steps to success %.1f\n", task.c_str(), emb.c_str(), ok,
              (long long)seeds, ok ? steps / ok : 0.0);
  return 0;
}
