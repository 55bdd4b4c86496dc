#include "sim/renderer.h"

#include <cmath>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "sim/env.h"

namespace vicx::sim {
namespace {

class RenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    EnvOptions o;
    o.task = "reach";
    auto env = Env::Create(o);
    ASSERT_TRUE(env.ok()) << env.status();
    env_ = std::move(env).value();
    RenderOptions ro;
    ro.width = 96;
    ro.height = 96;
    auto r = Renderer::Create(env_->model(), ro);
    ASSERT_TRUE(r.ok()) << r.status();
    renderer_ = std::move(r).value();
    env_->Reset(0);
  }
  Frame Render() {
    Frame f;
    EXPECT_TRUE(renderer_->Render(env_->model(), env_->data(), &f).ok());
    return f;
  }
  // Pixels whose RGB differs between two frames.
  static std::vector<size_t> Changed(const Frame& a, const Frame& b) {
    std::vector<size_t> out;
    for (size_t i = 0; i < a.mask.pixels.size(); ++i) {
      if (std::memcmp(&a.rgb.pixels[3 * i], &b.rgb.pixels[3 * i], 3) != 0) out.push_back(i);
    }
    return out;
  }
  std::unique_ptr<Env> env_;
  std::unique_ptr<Renderer> renderer_;
};

// Project() must agree with the renderer: wherever the expert moves the hand, its projection
// lands on robot pixels, and the projections follow the hand across the frame.
TEST_F(RenderTest, ProjectedHandLandsOnTheRenderedArm) {
  double min_col = 1e9, max_col = -1e9;
  for (int n = 0; n < 40; ++n) {
    if (n % 8 == 0) env_->Reset(uint64_t(n));
    for (int k = 0; k < 6; ++k) env_->Step(env_->ExpertAction());
    const Frame f = Render();
    const auto [col, row] = renderer_->Project(env_->model(), env_->data(), env_->Hand());
    ASSERT_TRUE(std::isfinite(col) && std::isfinite(row));
    int robot = 0;
    for (int y = int(row) - 2; y <= int(row) + 2; ++y) {
      for (int x = int(col) - 2; x <= int(col) + 2; ++x) {
        if (x >= 0 && y >= 0 && x < 96 && y < 96) robot += f.mask.pixels[size_t(y) * 96 + x] != 0;
      }
    }
    EXPECT_GT(robot, 0) << "hand projected at (" << col << ", " << row << "), step " << n;
    min_col = std::min(min_col, col);
    max_col = std::max(max_col, col);
  }
  EXPECT_GT(max_col - min_col, 5.0);
  // A point far behind the camera has no image.
  const double* cam = env_->data()->cam_xpos;
  const double* R = env_->data()->cam_xmat;
  const int id = mj_name2id(env_->model(), mjOBJ_CAMERA, "corner4");
  const double* c = cam + 3 * id;
  const double* r = R + 9 * id;
  const std::array<double, 3> behind{c[0] + r[2], c[1] + r[5], c[2] + r[8]};
  EXPECT_TRUE(std::isnan(renderer_->Project(env_->model(), env_->data(), behind)[0]));
  // The matrix's centre is the camera's position.
  const auto centre = vicx::CameraCentre(renderer_->CameraMatrix(env_->model(), env_->data()));
  ASSERT_TRUE(centre.has_value());
  for (int k = 0; k < 3; ++k) EXPECT_NEAR((*centre)[size_t(k)], c[k], 1e-9) << "axis " << k;
}

// Renderers on different threads (vicx-videogen's request threads, each with its own oracle and
// contexts, handing them on between requests) render what one thread alone renders. The OSMesa
// crash LockGl prevents came once in several full grids (thousands of plans): too rare for a
// test to reproduce; this checks that serialised, migrating contexts keep rendering the same
// frames.
TEST(RenderThreads, RenderersOnManyThreadsRenderWhatOneThreadRenders) {
  constexpr int kThreads = 3, kFrames = 12;
  struct Worker {
    std::unique_ptr<Env> env;
    std::unique_ptr<Renderer> renderer;
    std::vector<std::vector<uint8_t>> masks;
  };
  auto run = [&](Worker* w, uint64_t seed) {
    w->masks.clear();
    w->env->Reset(seed);
    for (int k = 0; k < kFrames; ++k) {
      for (int s = 0; s < 4; ++s) w->env->Step(w->env->ExpertAction());
      Frame f;
      EXPECT_TRUE(w->renderer->Render(w->env->model(), w->env->data(), &f).ok());
      w->masks.push_back(f.arm_only.pixels);
    }
    w->renderer->ReleaseContext();  // the next round may run on another thread
  };
  std::vector<Worker> workers(kThreads);
  for (Worker& w : workers) {
    EnvOptions o;
    o.task = "reach";
    auto env = Env::Create(o);
    ASSERT_TRUE(env.ok()) << env.status();
    w.env = std::move(env).value();
    RenderOptions ro;
    ro.width = ro.height = 64;
    auto r = Renderer::Create(w.env->model(), ro);
    ASSERT_TRUE(r.ok()) << r.status();
    w.renderer = std::move(r).value();
    w.renderer->ReleaseContext();
  }
  std::vector<std::vector<std::vector<uint8_t>>> alone(kThreads);
  for (int i = 0; i < kThreads; ++i) {
    run(&workers[size_t(i)], uint64_t(i));
    alone[size_t(i)] = workers[size_t(i)].masks;
  }
  for (int round = 0; round < 3; ++round) {  // each worker on a new thread every round
    std::vector<std::thread> threads;
    for (int i = 0; i < kThreads; ++i) threads.emplace_back(run, &workers[size_t(i)], uint64_t(i));
    for (std::thread& t : threads) t.join();
    for (int i = 0; i < kThreads; ++i) {
      EXPECT_TRUE(workers[size_t(i)].masks == alone[size_t(i)])
          << "worker " << i << " round " << round;
    }
  }
}

TEST_F(RenderTest, ArmOnlyFrameIsRgbInsideTheMaskAndBlackOutside) {
  const Frame f = Render();
  ASSERT_EQ(f.rgb.width, 96);
  int robot = 0;
  for (size_t i = 0; i < f.mask.pixels.size(); ++i) {
    const uint8_t* arm = &f.arm_only.pixels[3 * i];
    if (f.mask.pixels[i]) {
      ++robot;
      EXPECT_EQ(std::memcmp(arm, &f.rgb.pixels[3 * i], 3), 0);
    } else {
      EXPECT_EQ(arm[0] | arm[1] | arm[2], 0);
    }
  }
  // The arm is in view but does not fill it.
  EXPECT_GT(robot, 96 * 96 / 50);
  EXPECT_LT(robot, 96 * 96 / 2);
  EXPECT_GT(renderer_->robot_geom_count(), 10);
}

TEST_F(RenderTest, ObjectPixelsAreNeverRobotPixels) {
  // Move the puck (a task object): every pixel that changes is object or table, never robot.
  const Frame before = Render();
  const int joint = mj_name2id(env_->model(), mjOBJ_JOINT, "objjoint");
  double* q = env_->data()->qpos + env_->model()->jnt_qposadr[joint];
  q[0] += 0.08;
  q[1] -= 0.05;
  mj_forward(env_->model(), env_->data());
  const Frame after = Render();
  const auto changed = Changed(before, after);
  ASSERT_FALSE(changed.empty());
  for (size_t i : changed) {
    EXPECT_EQ(before.mask.pixels[i], 0) << "pixel " << i;
    EXPECT_EQ(after.mask.pixels[i], 0) << "pixel " << i;
  }
}

TEST_F(RenderTest, TablePixelsAreNeverRobotPixels) {
  const Frame before = Render();
  mjModel* m = const_cast<mjModel*>(env_->model());
  const int mat = mj_name2id(m, mjOBJ_MATERIAL, "table_mat");
  ASSERT_GE(mat, 0);
  m->mat_rgba[4 * mat + 1] = 0.2f;  // tint the table
  const Frame after = Render();
  const auto changed = Changed(before, after);
  ASSERT_GT(changed.size(), 200u);
  for (size_t i : changed) EXPECT_EQ(after.mask.pixels[i], 0) << "pixel " << i;
}

TEST_F(RenderTest, RenderingIsDeterministicAndFollowsTheArm) {
  const Frame a = Render(), b = Render();
  EXPECT_EQ(a.rgb.pixels, b.rgb.pixels);
  EXPECT_EQ(a.mask.pixels, b.mask.pixels);
  for (int i = 0; i < 40; ++i) env_->Step({-1, 1, 0.5, 0});
  const Frame moved = Render();
  EXPECT_NE(moved.mask.pixels, a.mask.pixels);
}

TEST_F(RenderTest, BadOptionsAreRefused) {
  RenderOptions ro;
  ro.camera = "no_such_camera";
  EXPECT_EQ(Renderer::Create(env_->model(), ro).status().code(),
            absl::StatusCode::kInvalidArgument);
  ro = RenderOptions();
  ro.width = 100000;
  EXPECT_FALSE(Renderer::Create(env_->model(), ro).ok());
  ro.width = env_->model()->vis.global.offwidth + 1;
  EXPECT_FALSE(Renderer::Create(env_->model(), ro).ok());
}

TEST(ShadowMap, CappedAtFourTexelsPerPixelNeverGrown) {
  EXPECT_EQ(ShadowMapSize(4096, 224, 224), 1024);  // Meta-World's scenes at our render size
  EXPECT_EQ(ShadowMapSize(4096, 1024, 512), 4096);
  EXPECT_EQ(ShadowMapSize(2048, 640, 480), 2048);  // 2560 wanted: the model's is smaller
  EXPECT_EQ(ShadowMapSize(0, 224, 224), 0);        // our scenes cast no shadows
}

}  // namespace
}  // namespace vicx::sim
