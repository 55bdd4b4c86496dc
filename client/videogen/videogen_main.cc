// `vicx-videogen [--listen HOST:PORT] [--profile generative] [--knob value ...]`: the oracle
// video planner as a vicx.v1.VideoPlanner endpoint (with grpc.health.v1 and reflection).
//
// A stand-in for a video generation model: it continues the client's simulation with the
// scripted expert and degrades the plan by the profile (client/loop/plan_degradation.h). Every flag
// can also be set from the environment (VICX_<FLAG>). SIGTERM/SIGINT stop it after in-flight
// requests finish (up to --grace-ms).
#include <csignal>
#include <cstdio>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "client/tools/cli.h"
#include "client/videogen/videogen_service.h"
#include "core/base/flags.h"

namespace vicx {
namespace {

int Main(int argc, char** argv) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("vicx-videogen"));
  std::string listen = "127.0.0.1:50061", camera = "corner4", gl = "osmesa", scene_dir;
  int width = sim::kDefaultRenderSize, height = sim::kDefaultRenderSize, max_concurrent = 2;
  int grace_ms = 5000;
  bool full_scene = false;
  DegradationFlags deg;
  FlagSet f("vicx-videogen",
            "The oracle video planner (a stand-in for a video model) over vicx.v1.VideoPlanner.");
  f.String("listen", &listen, "gRPC address host:port (port 0: pick a free one)");
  f.Int("width", &width, "frame width in pixels");
  f.Int("height", &height, "frame height in pixels");
  f.String("camera", &camera, "camera name");
  f.String("gl", &gl, "offscreen GL backend: osmesa or egl");
  f.String("scene-dir", &scene_dir, kSceneDirHelp);
  f.Bool("full-scene", &full_scene, "send full-scene frames with render masks, not arm-only ones");
  f.Int("max-concurrent", &max_concurrent, "requests planned at once (one oracle each)");
  f.Int("grace-ms", &grace_ms, "on SIGTERM: time in-flight requests get to finish");
  deg.Register(f);
  if (int rc = ParseOrExit(f, argc - 1, argv + 1); rc >= 0) return rc;
  OracleOptions o;
  auto profile = deg.Resolve();
  if (!profile.ok()) return Fail(profile.status());
  o.profile = *profile;
  o.full_scene = full_scene;
  o.scene_dir = scene_dir;
  o.render.width = width;
  o.render.height = height;
  o.render.camera = camera;
  auto backend = sim::ParseGlBackend(gl);
  if (!backend.ok())
    return Fail(absl::InvalidArgumentError("--gl: " + std::string(backend.status().message())));
  o.render.backend = *backend;
  if (width < 16 || height < 16 || width > 1024 || height > 1024) {
    return Fail(absl::InvalidArgumentError("--width/--height: must be within 16..1024"));
  }
  if (max_concurrent < 1 || max_concurrent > 64) {
    return Fail(absl::InvalidArgumentError("--max-concurrent: must be within 1..64"));
  }
  if (grace_ms < 0) return Fail(absl::InvalidArgumentError("--grace-ms: must be >= 0"));
  // Fail on a bad option before listening (OraclePlanner::Create checks the profile).
  if (auto probe = OraclePlanner::Create(o); !probe.ok()) return Fail(probe.status());

  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  VideogenService service(o, max_concurrent);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen, grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  builder.SetMaxSendMessageSize(256 << 20);
  builder.SetMaxReceiveMessageSize(64 << 20);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    return Fail(absl::UnavailableError(absl::StrCat("--listen: cannot listen on ", listen)));
  }
  server->GetHealthCheckService()->SetServingStatus("vicx.v1.VideoPlanner", true);
  spdlog::info("profile '{}', {}x{} {}, {} frames", o.profile.name, width, height, camera,
               full_scene ? "full-scene" : "arm-only");
  std::printf("vicx-videogen: serving on port %d\n", port);
  std::fflush(stdout);
  int sig = 0;
  while (sigwait(&signals, &sig) != 0) {
  }
  spdlog::info("signal {}: stopping", sig);
  server->GetHealthCheckService()->SetServingStatus("vicx.v1.VideoPlanner", false);
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(grace_ms));
  return 0;
}

}  // namespace
}  // namespace vicx

int main(int argc, char** argv) { return vicx::Main(argc, argv); }
