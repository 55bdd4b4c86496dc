// True-state replay: the upper bound of any translator. For each task and seed, the scripted
// expert's rollout is recorded as robot states (one per env step, as plan videos have one frame
// per step), the scene is restored to its start, and the states are executed by PID tracking
// (sim/state_tracker.h). Prints the success rate per task and the steps taken.
//   replay_bench [--tasks all|a,b] [--seeds 20] [--seed-start 0]
//                [--embodiment canonical|industrial] [--scene-dir ../shared/metaworld-assets]
//                [--kp 1 ...]
// With --scene-dir, "all" is the tasks that run on Meta-World's scenes (not our stress task),
// and the arm is theirs (metaworld).
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_split.h"
#include "client/tools/cli.h"
#include "core/base/flags.h"
#include "sim/env.h"
#include "sim/state_tracker.h"
#include "sim/task_registry.h"

using namespace vicx;
using namespace vicx::sim;

int main(int argc, char** argv) {
  std::string tasks = "all", emb, scene_dir;
  int seeds = 20;
  int64_t seed_start = 0;
  TrackerOptions t;
  FlagSet f("replay_bench", "PID replay of the expert's true states, per task.");
  f.String("tasks", &tasks, "comma-separated tasks or 'all'");
  f.Int("seeds", &seeds, "seeds per task");
  f.Int("seed-start", &seed_start,
        "first seed (collect's default range starts at 0, eval's at "
        "100000)");
  f.String("scene-dir", &scene_dir, kSceneDirHelp);
  f.String("embodiment", &emb, kEmbodimentHelp);
  f.Double("kp", &t.kp, "proportional gain (action per cm)");
  f.Double("ki", &t.ki, "integral gain");
  f.Double("kd", &t.kd, "derivative gain");
  f.Double("kv", &t.kv, "feed-forward gain on the plan's velocity");
  f.Int("steps-per-waypoint", &t.steps_per_waypoint, "env steps per waypoint at most");
  f.Double("tolerance", &t.tolerance_m, "waypoint reached within this distance (m)");
  f.Int("gripper-lookahead", &t.gripper_lookahead, "waypoints ahead that decide the gripper");
  f.Double("close-below", &t.close_below, "plan opening under which the gripper closes");
  f.Int("final-hold-steps", &t.final_hold_steps, "extra steps on the last waypoint");
  f.Double("final-push", &t.final_push_m,
           "metres the last waypoint's target runs past it along the plan's last motion");
  if (int rc = ParseOrExit(f, argc - 1, argv + 1); rc >= 0) return rc;
  auto embodiment = ResolveEmbodiment(emb, !scene_dir.empty(), "--embodiment");
  if (!embodiment.ok()) return Fail(embodiment.status());
  if (seeds < 1 || seed_start < 0) {
    return Fail(absl::InvalidArgumentError("--seeds: must be >= 1, --seed-start >= 0"));
  }
  const std::vector<std::string> names = tasks != "all"
                                             ? std::vector<std::string>(absl::StrSplit(tasks, ','))
                                         : scene_dir.empty() ? AllTaskNames()
                                                             : MetaWorldTaskNames();
  std::printf("%s scenes, %s, seeds %lld..%lld\n\n", scene_dir.empty() ? "our" : "Meta-World's",
              EmbodimentName(*embodiment).c_str(), (long long)seed_start,
              (long long)(seed_start + seeds - 1));
  std::printf("| task | expert SR | replay SR | expert steps (mean) | replay steps (mean) |\n");
  std::printf("|---|---|---|---|---|\n");
  int total = 0, total_ok = 0, total_expert = 0;
  for (const std::string& name : names) {
    EnvOptions o;
    o.task = name;
    o.embodiment = *embodiment;
    o.scene_dir = scene_dir;
    auto env = Env::Create(o);
    if (!env.ok()) return Fail(env.status());
    int expert_ok = 0, replay_ok = 0;
    double expert_steps = 0, replay_steps = 0;
    for (int s = 0; s < seeds; ++s) {
      Env& e = **env;
      e.Reset(uint64_t(seed_start + s));
      const Snapshot start = e.Save();
      const std::vector<RobotState> plan = RecordExpertStates(e);
      expert_ok += e.succeeded();
      expert_steps += e.step();
      if (!e.Restore(start).ok()) return 1;
      const TrackResult tr = TrackStates(e, plan, t);
      replay_ok += tr.success;
      replay_steps += tr.steps;
    }
    total += seeds;
    total_ok += replay_ok;
    total_expert += expert_ok;
    std::printf("| %s | %.0f%% | %.0f%% | %.0f | %.0f |\n", name.c_str(), 100.0 * expert_ok / seeds,
                100.0 * replay_ok / seeds, expert_steps / seeds, replay_steps / seeds);
  }
  std::printf("\nexpert overall: %d / %d (%.1f%%)\n", total_expert, total,
              100.0 * total_expert / total);
  std::printf("replay overall: %d / %d (%.1f%%)\n", total_ok, total, 100.0 * total_ok / total);
  return 0;
}
