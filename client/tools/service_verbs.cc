// `vicx translate` and `vicx bench`: the command-line face of TranslatorClient.
#include <cstdio>

#include <spdlog/spdlog.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/eval/load_bench.h"
#include "client/loop/external_plan.h"
#include "client/loop/plan_translators.h"
#include "client/rpc/trajectory_text.h"
#include "client/rpc/translator_client.h"
#include "client/tools/cli.h"
#include "core/base/file_util.h"
#include "core/base/math_threads.h"
#include "core/image/segment.h"
#include "core/image/video.h"
#include "core/segmenter/arm_segmenter.h"
#include "proto/frame_codec.h"
#include "sim/env.h"

namespace vicx {
namespace {

namespace pb = vicx::v1;

// Flags every verb that calls a server takes.
struct ConnectFlags {
  std::string server = "127.0.0.1:50051", tls_ca, tls_server_name, token_file;
  int deadline_ms = 10000, attempts = 4;

  void Register(FlagSet& f) {
    f.String("server", &server, "vicx-server address host:port");
    f.String("tls-ca", &tls_ca, "PEM root certificates: use TLS and trust these");
    f.String("tls-server-name", &tls_server_name, "name to check in the server's certificate");
    f.String("auth-token-file", &token_file, "file holding the bearer token");
    f.Int("deadline-ms", &deadline_ms, "deadline of each attempt");
    f.Int("attempts", &attempts, "attempts per call (UNAVAILABLE is retried with backoff)");
  }
  absl::StatusOr<ClientOptions> Options(const std::string& address) const {
    ClientOptions o;
    o.address = address;
    o.tls_ca_file = tls_ca;
    o.tls_server_name = tls_server_name;
    if (deadline_ms < 1) return absl::InvalidArgumentError("--deadline-ms: must be >= 1");
    if (attempts < 1 || attempts > 20)
      return absl::InvalidArgumentError("--attempts: must be within 1..20");
    o.deadline = std::chrono::milliseconds(deadline_ms);
    o.max_attempts = attempts;
    if (!token_file.empty()) {
      auto t = ReadFile(token_file);
      if (!t.ok())
        return absl::InvalidArgumentError(
            absl::StrCat("--auth-token-file: ", t.status().message()));
      o.auth_token = std::string(absl::StripAsciiWhitespace(*t));
    }
    return o;
  }
};

absl::StatusOr<pb::TranslateOptions> RequestOptions(int num_refs, const std::string& exclude) {
  if (num_refs < 0 || num_refs > 32)
    return absl::InvalidArgumentError("--num-refs: must be within 0..32");
  pb::TranslateOptions o;
  o.set_num_refs(uint32_t(num_refs));
  o.set_input_kind(pb::INPUT_KIND_ARM_ONLY);
  for (const std::string& e : SplitList(exclude)) o.add_exclude_episodes(e);
  return o;
}

}  // namespace

int TranslateCommand(int argc, char** argv) {
  ConnectFlags cf;
  std::string out, format, exclude, input = "full-scene", segmenter_dir, save_arm;
  int num_refs = 5, max_frames = 4096;
  FlagSet f("vicx translate",
            "Sends a video to a vicx-server and prints (or writes) one robot state per frame:\n"
            "x, y, z in metres and the gripper opening. A full-scene video (what a video model\n"
            "makes; the default) is cut out by the server's learned arm segmenter, or here with\n"
            "--segmenter; --input arm-only sends robot-on-black frames as they are.\n"
            "Any size and frame rate: every decoded frame is one state (the frame rate is not\n"
            "read), and frames are sent at their own size; the segmenter masks each at that\n"
            "size, and the server shrinks them to 224 px on the longer side, aspect kept (not\n"
            "padded). The model reads a square 224 x 224 render best: crop or pad to the\n"
            "training camera's square view first when you can. Files: anything OpenCV's FFmpeg\n"
            "reader opens (H.264 or MPEG-4 in MP4, MKV, AVI), a directory of PNG/JPEG frames,\n"
            "or a dataset episode directory (its arm-only frames: use --input arm-only; its\n"
            "rgb/ folder is the full scene).");
  f.SetArguments("VIDEO|FRAME_DIR|EPISODE_DIR");
  cf.Register(f);
  f.String("out", &out, "write the trajectory here (.csv or .json) instead of stdout");
  f.String("format", &format, "csv or json (default: from --out's extension, else csv)");
  f.String("input", &input, "full-scene or arm-only: what the video's frames show");
  f.String("segmenter", &segmenter_dir,
           "segment full-scene frames here with this learned segmenter (its directory) and send\n"
           "      the arm-only frames with their masks (empty: the server segments)");
  f.String(
      "save-arm", &save_arm,
      "write the arm-only frames sent as DIR/%06d.png (a frame directory for --input\n"
      "      arm-only) and their masks as DIR/mask/%06d.png; needs --segmenter for full-scene\n"
      "      input");
  f.Int("num-refs", &num_refs, "references per frame (0: the model without context)");
  f.String("exclude-episodes", &exclude, "comma-separated episode ids never retrieved");
  f.Int("max-frames", &max_frames, "refuse longer videos");
  if (int rc = ParseOrExit(f, argc, argv, /*allow_positional=*/true); rc >= 0) return rc;
  if (f.positional().size() != 1) {
    return Fail(absl::InvalidArgumentError("VIDEO: exactly one video file or frame directory"));
  }
  if (format.empty()) format = absl::EndsWith(out, ".json") ? "json" : "csv";
  if (format != "csv" && format != "json") {
    return Fail(absl::InvalidArgumentError("--format: csv or json"));
  }
  if (input != "full-scene" && input != "arm-only") {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--input: '", input, "' is not full-scene or arm-only")));
  }
  const bool full_scene = input == "full-scene";
  if (!full_scene && !segmenter_dir.empty()) {
    return Fail(absl::InvalidArgumentError("--segmenter: only for --input full-scene"));
  }
  if (full_scene && segmenter_dir.empty() && !save_arm.empty()) {
    return Fail(absl::InvalidArgumentError(
        "--save-arm: the server's segmentation is not sent back; give --segmenter DIR to "
        "segment here"));
  }
  if (max_frames < 1) return Fail(absl::InvalidArgumentError("--max-frames: must be >= 1"));
  auto opts = RequestOptions(num_refs, exclude);
  if (!opts.ok()) return Fail(opts.status());
  std::unique_ptr<ArmSegmenter> segmenter;
  if (!segmenter_dir.empty()) {
    auto seg = ArmSegmenter::Load(segmenter_dir);
    if (!seg.ok())
      return Fail(
          absl::Status(seg.status().code(), absl::StrCat("--segmenter: ", seg.status().message())));
    segmenter = std::move(*seg);
  }
  auto co = cf.Options(cf.server);
  if (!co.ok()) return Fail(co.status());
  auto frames = ReadVideoFrames(f.positional()[0], max_frames);
  if (!frames.ok()) return Fail(frames.status());
  std::vector<Image> masks;
  if (segmenter != nullptr) {
    for (size_t i = 0; i < frames->size(); ++i) {
      auto mask = segmenter->Mask((*frames)[i]);
      if (!mask.ok()) return Fail(mask.status());
      auto arm = ArmOnlyUnderMask((*frames)[i], *mask);
      if (!arm.ok()) return Fail(arm.status());
      (*frames)[i] = *std::move(arm);
      masks.push_back(*std::move(mask));
    }
  } else if (full_scene) {
    opts->set_input_kind(pb::INPUT_KIND_FULL_SCENE);
    opts->mutable_segmentation()->set_method(pb::Segmentation::METHOD_LEARNED);
  }
  if (!save_arm.empty()) {
    const std::string mask_dir = JoinPath(save_arm, "mask");
    if (absl::Status st = MakeDirs(masks.empty() ? save_arm : mask_dir); !st.ok()) return Fail(st);
    for (size_t i = 0; i < frames->size(); ++i) {
      const std::string name = absl::StrFormat("%06d.png", i);
      absl::Status st = WritePngAtomic(JoinPath(save_arm, name), (*frames)[i]);
      if (st.ok() && !masks.empty()) st = WritePngAtomic(JoinPath(mask_dir, name), masks[i]);
      if (!st.ok()) return Fail(st);
    }
  }
  auto client = TranslatorClient::Connect(*co);
  if (!client.ok()) return Fail(client.status());
  pb::TranslateVideoRequest req;
  *req.mutable_options() = *opts;
  if (absl::Status st = EncodeFrames(*frames, pb::IMAGE_ENCODING_PNG, req.mutable_frames(),
                                     masks.empty() ? nullptr : &masks);
      !st.ok())
    return Fail(st);
  auto resp = (*client)->TranslateVideo(req);
  if (!resp.ok()) return Fail(resp.status());
  const std::string text = format == "json" ? TrajectoryJson(*resp) : TrajectoryCsv(*resp);
  if (out.empty()) {
    std::fputs(text.c_str(), stdout);
  } else if (absl::Status st = WriteFileAtomic(out, text); !st.ok()) {
    return Fail(st);
  }
  spdlog::info("translate: {} frames ({}{}), N = {}, model {}, server total {:.1f} ms",
               resp->states_size(), input,
               !full_scene            ? ""
               : segmenter != nullptr ? ", segmented here"
                                      : ", segmented by the server",
               resp->num_refs(), resp->model_id(), resp->timings().total_ms());
  return 0;
}

int BenchCommand(int argc, char** argv) {
  ConnectFlags cf;
  std::string servers, labels, video, levels = "1,2,4,8,16", model, store, ann;
  int num_refs = 5, frames = 25, warmup = 10, runs = 50;
  double seconds = 5;
  FlagSet f("vicx bench",
            "Load benchmark: TranslateVideo at each concurrency level against one or more\n"
            "running vicx-servers (measured side by side), with an optional in-process baseline.");
  cf.Register(f);
  f.String("servers", &servers, "comma-separated addresses (default: --server)");
  f.String("labels", &labels, "comma-separated names of the servers in the report");
  f.String("video", &video,
           "video file or frame directory (required); its first --frames frames are sent");
  f.Int("frames", &frames, "frames per request");
  f.String("concurrency", &levels, "comma-separated concurrency levels");
  f.Double("seconds", &seconds, "duration of each level per server");
  f.Int("warmup", &warmup, "warm-up requests per server");
  f.Int("num-refs", &num_refs, "references per frame");
  f.String("model", &model, "in-process baseline: model directory (with --store)");
  f.String("store", &store, "in-process baseline: store directory");
  f.String("ann-index", &ann, "in-process baseline: the servers' --ann-index");
  f.Int("baseline-runs", &runs, "in-process baseline runs");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(video, "--video", "a video"); !st.ok()) return Fail(st);
  if (frames < 1 || frames > 4096)
    return Fail(absl::InvalidArgumentError("--frames: must be within 1..4096"));
  if (warmup < 0) return Fail(absl::InvalidArgumentError("--warmup: must be >= 0"));
  if (model.empty() != store.empty()) {
    return Fail(
        absl::InvalidArgumentError("--model/--store: give both for the in-process baseline"));
  }
  LoadBenchOptions o;
  auto req = RequestOptions(num_refs, "");
  if (!req.ok()) return Fail(req.status());
  o.request_options = *req;
  o.seconds_per_level = seconds;
  o.warmup_requests = warmup;
  o.concurrency.clear();
  for (const std::string& l : SplitList(levels)) {
    int c = 0;
    if (!absl::SimpleAtoi(l, &c))
      return Fail(absl::InvalidArgumentError("--concurrency: '" + l + "' is not a number"));
    o.concurrency.push_back(c);
  }
  const auto addresses = SplitList(servers.empty() ? cf.server : servers);
  const auto names = SplitList(labels);
  if (!names.empty() && names.size() != addresses.size()) {
    return Fail(absl::InvalidArgumentError("--labels: one per server"));
  }
  for (size_t i = 0; i < addresses.size(); ++i) {
    auto co = cf.Options(addresses[i]);
    if (!co.ok()) return Fail(co.status());
    o.targets.push_back({names.empty() ? addresses[i] : names[i], *co});
  }
  auto all = ReadVideoFrames(video, 100000);
  if (!all.ok()) return Fail(all.status());
  if (int(all->size()) < frames) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--video: ", all->size(), " frames, --frames wants ", frames)));
  }
  o.video.assign(all->begin(), all->begin() + frames);
  SetMathThreads(1);
  InProcessBaseline base;
  if (!model.empty()) {
    auto b = MeasureInProcess(model, store, ann, o.video, num_refs, runs);
    if (!b.ok()) return Fail(b.status());
    base = *b;
  }
  auto result = RunLoadBench(o);
  if (!result.ok()) return Fail(result.status());
  std::printf("vicx bench: TranslateVideo, %d frames %dx%d, N = %d, %.1f s per level\n", frames,
              o.video[0].width, o.video[0].height, num_refs, seconds);
  std::fputs(FormatLoadBench(*result, model.empty() ? nullptr : &base).c_str(), stdout);
  return 0;
}

int ExecuteCommand(int argc, char** argv) {
  ConnectFlags cf;
  std::string task, embodiment, translator = "v2t5", scene_dir;
  int64_t seed = int64_t(100000);
  int max_frames = 512;
  bool full_scene = false;
  FlagSet f("vicx execute",
            "Open loop (Algorithm 2 with C = 0): translates one external plan video (an MP4 or a\n"
            "frame directory, its first frame the scene after reset with SEED) on a vicx-server,\n"
            "executes the states by PID tracking in the simulator and prints the outcome.");
  f.SetArguments("PLAN_VIDEO --task TASK --seed SEED");
  cf.Register(f);
  f.String("task", &task, "task the plan is for (required)");
  f.Int("seed", &seed, "the episode's reset seed");
  f.String("embodiment", &embodiment, kEmbodimentHelp);
  f.String("scene-dir", &scene_dir, kSceneDirHelp);
  f.String("translator", &translator, "v2t5, v2t0 or knn");
  f.Bool("full-scene", &full_scene, "the video shows the full scene: segment it by colour key");
  f.Int("max-frames", &max_frames, "refuse longer videos");
  if (int rc = ParseOrExit(f, argc, argv, /*allow_positional=*/true); rc >= 0) return rc;
  if (f.positional().size() != 1) {
    return Fail(
        absl::InvalidArgumentError("PLAN_VIDEO: exactly one video file or frame directory"));
  }
  if (absl::Status st = Required(task, "--task", "a task name"); !st.ok()) return Fail(st);
  if (seed < 0) return Fail(absl::InvalidArgumentError("--seed: must be >= 0"));
  if (max_frames < 2) return Fail(absl::InvalidArgumentError("--max-frames: must be >= 2"));
  ExternalPlan plan;
  plan.task = task;
  plan.seed = uint64_t(seed);
  plan.full_scene = full_scene;
  auto kind = ParseTranslator(translator);
  if (!kind.ok())
    return Fail(
        absl::InvalidArgumentError(absl::StrCat("--translator: ", kind.status().message())));
  plan.translator = *kind;
  auto emb = sim::ResolveEmbodiment(embodiment, !scene_dir.empty(), "--embodiment");
  if (!emb.ok()) return Fail(emb.status());
  plan.embodiment = *emb;
  plan.scene_dir = scene_dir;
  auto frames = ReadVideoFrames(f.positional()[0], max_frames);
  if (!frames.ok()) return Fail(frames.status());
  plan.frames = std::move(*frames);
  const int plan_frames = int(plan.frames.size());
  auto co = cf.Options(cf.server);
  if (!co.ok()) return Fail(co.status());
  auto client = TranslatorClient::Connect(*co);
  if (!client.ok()) return Fail(client.status());
  auto r = ExecuteExternalPlan(std::move(plan), **client);
  if (!r.ok()) return Fail(r.status());
  std::printf("open loop: %s, %d plan frames, %d env steps, %s\n", task.c_str(), plan_frames,
              r->steps, r->success ? "success" : "failure");
  return 0;
}

}  // namespace vicx
