// `vicx translate` on video files, against a real vicx-server with a learned segmenter: an
// ffmpeg-written H.264 MP4 of full-scene frames (an odd size, 30 fps) translates, cut out by
// the server or here (--segmenter, with --save-arm) to the same trajectory; arm-only input still
// works; a corrupt file is a clear error and a non-zero exit.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "absl/strings/str_split.h"
#include "client/eval/service_process.h"
#include "core/base/file_util.h"
#include "core/image/image.h"
#include "core/testing/arm_segmenter_test_util.h"
#include "core/testing/run_process.h"
#include "core/testing/test_tmp.h"
#include "server/test/tiny_bundle.h"

namespace vicx {
namespace {

// Episode 2's tiny arm over a lit, textured wall: a full scene the segmenter must cut.
Image SceneFrame(int frame) {
  const Image arm = server::testing::TinyArmFrame(2, frame, 24);
  Image out(arm.width, arm.height, 3);
  for (int y = 0; y < arm.height; ++y) {
    for (int x = 0; x < arm.width; ++x) {
      const uint8_t* a = arm.row(y) + 3 * x;
      uint8_t* p = out.row(y) + 3 * x;
      const bool robot = a[0] || a[1] || a[2];
      p[0] = robot ? a[0] : uint8_t(40 + (x * 3) % 50);
      p[1] = robot ? a[1] : uint8_t(90 + y);
      p[2] = robot ? a[2] : uint8_t(160 + (x + y) % 40);
    }
  }
  return out;
}

// The CSV's data rows.
int Rows(const std::string& csv_path) {
  auto text = ReadFile(csv_path);
  if (!text.ok()) return -1;
  int rows = 0;
  for (absl::string_view line : absl::StrSplit(*text, '\n', absl::SkipEmpty())) {
    if (!line.empty() && (line[0] == '-' || (line[0] >= '0' && line[0] <= '9'))) ++rows;
  }
  return rows;
}

TEST(TranslateCli, FullSceneMp4sTranslateAndCorruptFilesFailClearly) {
  const std::string dir = testing::ScratchDir();
  auto bundle = server::testing::MakeTinyBundle(JoinPath(dir, "bundle"));
  ASSERT_TRUE(bundle.ok()) << bundle.status();
  const std::string seg = testing::WriteArmSegmenterRandomWeights(JoinPath(dir, "segmenter"), 7);
  auto server = ServiceProcess::Start(
      VICX_SERVER, {"--store", bundle->store_dir, "--model", bundle->model_dir, "--segmenter", seg},
      JoinPath(dir, "server.log"), std::chrono::seconds(60));
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string addr = (*server)->address();

  const std::string frames = JoinPath(dir, "frames");
  ASSERT_TRUE(MakeDirs(frames).ok());
  for (int i = 0; i < 24; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "/%04d.png", i);
    ASSERT_TRUE(WritePngAtomic(frames + name, SceneFrame(i)).ok());
  }
  // H.264 at 97 x 75 (4:4:4: 4:2:0 needs even sides), 30 fps.
  const std::string mp4 = JoinPath(dir, "scene.mp4");
  ASSERT_EQ(testing::RunLogged({"/usr/bin/ffmpeg", "-v", "error", "-y", "-framerate", "30", "-i",
                                frames + "/%04d.png", "-vf", "scale=97:75", "-c:v", "libx264",
                                "-pix_fmt", "yuv444p", mp4},
                               JoinPath(dir, "ffmpeg.log")),
            0)
      << *ReadFile(JoinPath(dir, "ffmpeg.log"));

  const std::string log = JoinPath(dir, "translate.log");
  const std::string by_server = JoinPath(dir, "server.csv"), here = JoinPath(dir, "here.csv");
  ASSERT_EQ(
      testing::RunLogged({VICX_BIN, "translate", mp4, "--server", addr, "--out", by_server}, log),
      0)
      << *ReadFile(log);
  EXPECT_EQ(Rows(by_server), 24) << *ReadFile(by_server);
  const std::string arm_dir = JoinPath(dir, "arm");
  ASSERT_EQ(testing::RunLogged({VICX_BIN, "translate", mp4, "--server", addr, "--out", here,
                                "--segmenter", seg, "--save-arm", arm_dir},
                               log),
            0)
      << *ReadFile(log);
  // Cut out here or by the server, the same frames make the same trajectory.
  EXPECT_EQ(*ReadFile(here), *ReadFile(by_server));
  auto arm = ReadPng(JoinPath(arm_dir, "000000.png"));
  ASSERT_TRUE(arm.ok()) << arm.status();
  EXPECT_EQ(arm->width, 97);
  EXPECT_EQ(arm->height, 75);
  EXPECT_TRUE(PathExists(JoinPath(arm_dir, "mask/000023.png")));
  // Today's behaviour: arm-only frames as they are (what --save-arm wrote is such a directory).
  ASSERT_EQ(testing::RunLogged({VICX_BIN, "translate", arm_dir, "--input", "arm-only", "--server",
                                addr, "--out", JoinPath(dir, "arm.csv")},
                               log),
            0)
      << *ReadFile(log);
  // --save-arm without a local segmenter is refused before anything is sent.
  EXPECT_EQ(testing::RunLogged({VICX_BIN, "translate", mp4, "--server", addr, "--save-arm",
                                JoinPath(dir, "nowhere")},
                               log),
            2);
  EXPECT_NE(ReadFile(log)->find("--save-arm"), std::string::npos) << *ReadFile(log);

  const std::string corrupt = JoinPath(dir, "corrupt.mp4");
  ASSERT_TRUE(WriteFileAtomic(corrupt, std::string(4096, '\x17')).ok());
  const int rc = testing::RunLogged({VICX_BIN, "translate", corrupt, "--server", addr}, log);
  EXPECT_NE(rc, 0);
  EXPECT_NE(ReadFile(log)->find("corrupt.mp4"), std::string::npos) << *ReadFile(log);
}

}  // namespace
}  // namespace vicx
