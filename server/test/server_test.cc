// Integration tests: the real vicx-server (VicxServer) on an ephemeral loopback port, a tiny
// model and store on disk, and real gRPC clients (TranslatorClient and raw stubs).
#include "server/vicx_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <set>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/rpc/translator_client.h"
#include "core/base/file_util.h"
#include "core/encoders/encoder.h"
#include "core/encoders/pose_cnn.h"
#include "core/image/segment.h"
#include "core/segmenter/arm_segmenter.h"
#include "core/testing/arm_segmenter_test_util.h"
#include "core/testing/pose_cnn_test_util.h"
#include "core/testing/test_tmp.h"
#include "core/translator/translator.h"
#include "core/v2t/model.h"
#include "proto/frame_codec.h"
#include "server/test/tiny_bundle.h"

namespace vicx::server {
namespace {

namespace pb = vicx::v1;
using testing::MakeTinyBundle;
using testing::TinyArmFrame;
using testing::TinyBundle;

// GET http://127.0.0.1:PORT/PATH, the body ("" on failure).
std::string HttpGet(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(uint16_t(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string out;
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0) {
    const std::string req =
        "GET " + path + " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n";
    if (write(fd, req.data(), req.size()) == ssize_t(req.size())) {
      char buf[4096];
      ssize_t n;
      while ((n = read(fd, buf, sizeof(buf))) > 0) out.append(buf, size_t(n));
    }
  }
  close(fd);
  const size_t body = out.find("\r\n\r\n");
  return body == std::string::npos ? "" : out.substr(body + 4);
}

// The value of the sample line starting with `series` (name and labels exactly), or -1.
double Metric(const std::string& text, const std::string& series) {
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    if (absl::StartsWith(line, series + " ")) {
      double v = 0;
      if (absl::SimpleAtod(line.substr(series.size() + 1), &v)) return v;
    }
  }
  return -1;
}

pb::TranslateVideoRequest VideoRequest(const std::vector<Image>& frames) {
  pb::TranslateVideoRequest req;
  for (const Image& f : frames) *req.add_frames() = *EncodeFrame(f, pb::IMAGE_ENCODING_PNG);
  return req;
}

std::vector<Image> LongVideo(int frames, int size) {
  std::vector<Image> v;
  for (int f = 0; f < frames; ++f) v.push_back(TinyArmFrame(f % 6, f, frames, size));
  return v;
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = vicx::testing::ScratchDir();
    auto b = MakeTinyBundle(JoinPath(root_, "bundle"));
    ASSERT_TRUE(b.ok()) << b.status();
    bundle_ = std::move(*b);
  }

  ServerOptions Options() const {
    ServerOptions o;
    o.bundle.model_dir = bundle_.model_dir;
    o.bundle.store_dir = bundle_.store_dir;
    o.listen = "127.0.0.1:0";
    o.metrics_listen = "127.0.0.1:0";
    o.batcher.max_delay = std::chrono::microseconds(500);
    // SlowRequest's 500 frames take about 30 s under TSan on a slow machine: the server's own
    // cap must not be what ends the tests that wait for them (the client's deadline is 60 s).
    o.service.max_request_time = std::chrono::seconds(120);
    return o;
  }

  void Start(ServerOptions o) {
    auto s = VicxServer::Start(std::move(o));
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    ASSERT_TRUE(server_->WaitLoaded().ok());
  }
  void Start() { Start(Options()); }

  std::unique_ptr<TranslatorClient> Client(const std::string& token = "",
                                           const std::string& ca = "") const {
    ClientOptions o;
    o.address = absl::StrCat(ca.empty() ? "127.0.0.1" : "localhost", ":", server_->port());
    o.auth_token = token;
    o.tls_ca_file = ca;
    o.max_attempts = 1;
    o.deadline = std::chrono::seconds(60);
    auto c = TranslatorClient::Connect(o);
    EXPECT_TRUE(c.ok()) << c.status();
    return std::move(*c);
  }

  // The same translation in process, on the same files.
  Translation InProcess(const std::vector<Image>& frames, const TranslateOptions& o) const {
    auto loaded = LoadTranslator(bundle_.model_dir, bundle_.store_dir);
    EXPECT_TRUE(loaded.ok()) << loaded.status();
    auto t = loaded->translator->Translate(frames, o);
    EXPECT_TRUE(t.ok()) << t.status();
    return *t;
  }

  // The model's id as the server should report it: its weights and calibration on disk.
  std::string ModelIdOnDisk() const {
    auto meta = v2t::ReadModelJson(JoinPath(bundle_.model_dir, "model.json"));
    auto c = calib::ReadCalibration(bundle_.model_dir);
    EXPECT_TRUE(meta.ok() && c.ok());
    return calib::ModelId(*meta, *c);
  }

  std::string Metrics() const { return HttpGet(server_->metrics_port(), "/metrics"); }

  static void ExpectStatesNear(const google::protobuf::RepeatedPtrField<pb::RobotState>& got,
                               const std::vector<RobotState>& want) {
    ASSERT_EQ(got.size(), int(want.size()));
    for (int i = 0; i < got.size(); ++i) {
      EXPECT_NEAR(got[i].x(), want[size_t(i)][0], 1e-5) << i;
      EXPECT_NEAR(got[i].y(), want[size_t(i)][1], 1e-5) << i;
      EXPECT_NEAR(got[i].z(), want[size_t(i)][2], 1e-5) << i;
      EXPECT_NEAR(got[i].gripper(), want[size_t(i)][3], 1e-5) << i;
    }
  }

  std::string root_;
  TinyBundle bundle_;
  std::unique_ptr<VicxServer> server_;
};

TEST_F(ServerTest, TranslateVideoEqualsTheInProcessTranslator) {
  Start();
  auto client = Client();
  for (int frames : {1, 25, 30, 90}) {
    std::vector<Image> video = frames == 30 ? bundle_.videos[2] : LongVideo(frames, 64);
    pb::TranslateVideoRequest req = VideoRequest(video);
    req.mutable_options()->add_exclude_episodes("ep2");
    req.mutable_options()->set_return_refs(true);
    auto resp = client->TranslateVideo(req);
    ASSERT_TRUE(resp.ok()) << resp.status();
    TranslateOptions o;
    o.filter.exclude_episodes = {"ep2"};
    ExpectStatesNear(resp->states(), InProcess(video, o).states);
    EXPECT_EQ(resp->num_refs(), 5u);
    EXPECT_EQ(resp->model_id().size(), 16u);
    EXPECT_EQ(resp->store_id().size(), 16u);
    ASSERT_EQ(resp->refs_size(), frames);
    for (const auto& fr : resp->refs()) {
      ASSERT_EQ(fr.refs_size(), 5);
      for (const auto& r : fr.refs()) EXPECT_NE(r.episode(), "ep2");
    }
    EXPECT_GT(resp->timings().total_ms(), 0);
  }
}

// The robot mask of a tiny arm-only frame (its lit pixels), and the frame with the arm darkened
// below any brightness threshold: what a black arm on the black background looks like.
Image MaskOf(const Image& arm_only) {
  Image m(arm_only.width, arm_only.height, 1);
  for (size_t i = 0; i < m.pixels.size(); ++i) {
    const uint8_t* p = &arm_only.pixels[3 * i];
    m.pixels[i] = (p[0] | p[1] | p[2]) ? 255 : 0;
  }
  return m;
}
Image Darkened(const Image& arm_only) {
  Image d = arm_only;
  for (uint8_t& v : d.pixels) v = uint8_t(v / 16);
  return d;
}

// A store built with the learned pose encoder serves: the server finds the encoder's weights by
// the sha256 the store records, on the encoder search path. Its frames are encoded on two
// threads per request, with the same result.
TEST_F(ServerTest, AStoreBuiltWithTheLearnedEncoderServes) {
  const std::string encoders = JoinPath(root_, "encoders");
  ASSERT_FALSE(vicx::testing::WritePoseCnnRandomWeights(encoders, 5).empty());
  ::setenv("VICX_ENCODER_PATH", encoders.c_str(), 1);
  auto b = MakeTinyBundle(JoinPath(root_, "learned"), 3, kPoseCnnName);
  ASSERT_TRUE(b.ok()) << b.status();
  bundle_ = std::move(*b);
  ServerOptions o = Options();
  o.service.encode_threads = 2;
  Start(std::move(o));
  auto resp = Client()->TranslateVideo(VideoRequest(bundle_.videos[1]));
  ASSERT_TRUE(resp.ok()) << resp.status();
  ExpectStatesNear(resp->states(), InProcess(bundle_.videos[1], {}).states);
  ::unsetenv("VICX_ENCODER_PATH");
}

TEST_F(ServerTest, AModelThatReadsMasksReadsTheMaskEachFrameCarries) {
  auto b = MakeTinyBundle(JoinPath(root_, "masked"), 3, "silhouette-mask");
  ASSERT_TRUE(b.ok()) << b.status();
  bundle_ = std::move(*b);
  Start();
  auto client = Client();
  const std::vector<Image>& lit = bundle_.videos[1];
  std::vector<Image> dark, masks;
  for (const Image& f : lit) {
    dark.push_back(Darkened(f));
    masks.push_back(MaskOf(f));
  }
  auto request = [&](const std::vector<Image>& frames, const std::vector<Image>* m) {
    pb::TranslateVideoRequest req;
    EXPECT_TRUE(EncodeFrames(frames, pb::IMAGE_ENCODING_PNG, req.mutable_frames(), m).ok());
    return req;
  };
  auto with_masks = client->TranslateVideo(request(dark, &masks));
  ASSERT_TRUE(with_masks.ok()) << with_masks.status();
  auto plain = client->TranslateVideo(request(lit, nullptr));
  ASSERT_TRUE(plain.ok()) << plain.status();
  // The dark arm with its masks is the lit arm, which its non-black pixels give in full.
  const Translation want = InProcess(masks, {});
  ExpectStatesNear(with_masks->states(), want.states);
  ExpectStatesNear(plain->states(), want.states);
  // Without its masks the dark arm is nothing the store holds.
  auto without = client->TranslateVideo(request(dark, nullptr));
  ASSERT_TRUE(without.ok()) << without.status();
  int differ = 0;
  for (int i = 0; i < without->states_size(); ++i) {
    differ += std::fabs(without->states(i).x() - with_masks->states(i).x()) > 1e-4;
  }
  EXPECT_GT(differ, 0);
  // A bad mask is named: its channels, its size.
  pb::TranslateVideoRequest bad = request(lit, &masks);
  bad.mutable_frames(3)->set_mask(*EncodePng(lit[3], 1));
  auto st = client->TranslateVideo(bad).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("frames[3].mask"), absl::string_view::npos) << st;
  bad = request(lit, &masks);
  bad.mutable_frames(2)->set_mask(*EncodePng(Image(8, 8, 1), 1));
  st = client->TranslateVideo(bad).status();
  EXPECT_NE(st.message().find("frames[2].mask: is 8x8"), absl::string_view::npos) << st;
}

// A full-scene version of a tiny video: the arm over a blue gradient wall.
std::vector<Image> OverScene(const std::vector<Image>& arm_only, Image* background) {
  const int w = arm_only[0].width, h = arm_only[0].height;
  *background = Image(w, h, 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = background->row(y) + 3 * x;
      p[0] = 20;
      p[1] = uint8_t(120 + x);
      p[2] = uint8_t(190 + y / 2);
    }
  }
  std::vector<Image> out;
  for (const Image& a : arm_only) {
    Image f = *background;
    for (size_t i = 0; i < a.pixels.size(); i += 3) {
      if (a.pixels[i] || a.pixels[i + 1] || a.pixels[i + 2]) {
        std::copy_n(a.pixels.begin() + ptrdiff_t(i), 3, f.pixels.begin() + ptrdiff_t(i));
      }
    }
    out.push_back(std::move(f));
  }
  return out;
}

// A full-scene request the server segments by its difference from `background`.
pb::TranslateVideoRequest BackgroundSegmentedRequest(const std::vector<Image>& scene,
                                                     const Image& background) {
  pb::TranslateVideoRequest req = VideoRequest(scene);
  req.mutable_options()->set_input_kind(pb::INPUT_KIND_FULL_SCENE);
  auto* seg = req.mutable_options()->mutable_segmentation();
  seg->set_method(pb::Segmentation::METHOD_BACKGROUND);
  *seg->mutable_background() = *EncodeFrame(background, pb::IMAGE_ENCODING_PNG);
  return req;
}

TEST_F(ServerTest, FullSceneFramesAreSegmentedAsTheRequestSays) {
  Start();
  auto client = Client();
  Image background;
  const std::vector<Image> scene = OverScene(bundle_.videos[4], &background);
  const pb::TranslateVideoRequest req = BackgroundSegmentedRequest(scene, background);
  auto resp = client->TranslateVideo(req);
  ASSERT_TRUE(resp.ok()) << resp.status();
  EXPECT_GE(resp->timings().segment_ms(), 0);
  std::vector<Image> segmented;
  for (const Image& f : scene) segmented.push_back(*SegmentByBackground(f, {background, 30}));
  ExpectStatesNear(resp->states(), InProcess(segmented, {}).states);
  // Without segmentation the scene would be read as one big robot: a different trajectory.
  auto unsegmented = client->TranslateVideo(VideoRequest(scene));
  ASSERT_TRUE(unsegmented.ok());
  EXPECT_GT(std::abs(unsegmented->states(0).x() - resp->states(0).x()) +
                std::abs(unsegmented->states(0).z() - resp->states(0).z()),
            1e-4);
}

TEST_F(ServerTest, FullSceneFramesAreCutOutByTheLearnedSegmenter) {
  ServerOptions o = Options();
  o.bundle.segmenter_dir =
      vicx::testing::WriteArmSegmenterRandomWeights(JoinPath(root_, "segmenter"), 4);
  Start(std::move(o));
  auto client = Client();
  auto info = client->GetInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  auto seg = ArmSegmenter::Load(JoinPath(root_, "segmenter"));
  ASSERT_TRUE(seg.ok()) << seg.status();
  EXPECT_EQ(info->segmenter().segmenter_id(), (*seg)->sha256());
  EXPECT_EQ(info->segmenter().logit_threshold(), 0.0);  // no calibration.json
  Image background;
  const std::vector<Image> scene = OverScene(bundle_.videos[4], &background);
  std::vector<Image> cut;
  for (const Image& f : scene) cut.push_back(*ArmOnlyUnderMask(f, *(*seg)->Mask(f)));
  const Translation want = InProcess(cut, {});
  // METHOD_LEARNED, and a FULL_SCENE request that names no method, both use it.
  for (auto method : {pb::Segmentation::METHOD_LEARNED, pb::Segmentation::METHOD_UNSPECIFIED}) {
    pb::TranslateVideoRequest req = VideoRequest(scene);
    req.mutable_options()->set_input_kind(pb::INPUT_KIND_FULL_SCENE);
    req.mutable_options()->mutable_segmentation()->set_method(method);
    auto resp = client->TranslateVideo(req);
    ASSERT_TRUE(resp.ok()) << resp.status();
    EXPECT_GT(resp->timings().segment_ms(), 0);
    ExpectStatesNear(resp->states(), want.states);
  }
  // A reload reads the segmenter again with the model and store.
  vicx::testing::WriteArmSegmenterRandomWeights(JoinPath(root_, "segmenter"), 5);
  ASSERT_TRUE(client->Reload().ok());
  auto after = client->GetInfo();
  ASSERT_TRUE(after.ok());
  EXPECT_NE(after->segmenter().segmenter_id(), info->segmenter().segmenter_id());
  EXPECT_EQ(after->segmenter().segmenter_id().size(), 64u);
}

TEST_F(ServerTest, LearnedSegmentationWithoutASegmenterIsAFailedPrecondition) {
  Start();
  auto client = Client();
  auto info = client->GetInfo();
  ASSERT_TRUE(info.ok());
  EXPECT_FALSE(info->has_segmenter());
  Image background;
  pb::TranslateVideoRequest req = VideoRequest(OverScene(bundle_.videos[4], &background));
  req.mutable_options()->set_input_kind(pb::INPUT_KIND_FULL_SCENE);
  req.mutable_options()->mutable_segmentation()->set_method(pb::Segmentation::METHOD_LEARNED);
  auto resp = client->TranslateVideo(req);
  ASSERT_FALSE(resp.ok());
  EXPECT_EQ(resp.status().code(), absl::StatusCode::kFailedPrecondition) << resp.status();
  EXPECT_TRUE(absl::StrContains(resp.status().message(), "--segmenter")) << resp.status();
  // With no method at all there is nothing to fall back on: the field is named.
  req.mutable_options()->mutable_segmentation()->clear_method();
  resp = client->TranslateVideo(req);
  ASSERT_FALSE(resp.ok());
  EXPECT_EQ(resp.status().code(), absl::StatusCode::kInvalidArgument) << resp.status();
  EXPECT_TRUE(absl::StrContains(resp.status().message(), "options.segmentation.method"));
}

TEST_F(ServerTest, AModelThatReadsMasksReadsTheSegmentersMask) {
  auto b = MakeTinyBundle(JoinPath(root_, "masked"), 3, "silhouette-mask");
  ASSERT_TRUE(b.ok()) << b.status();
  bundle_ = std::move(*b);
  Start();
  auto client = Client();
  std::vector<Image> dark;
  for (const Image& f : bundle_.videos[4]) dark.push_back(Darkened(f));
  Image background;
  const std::vector<Image> scene = OverScene(dark, &background);
  const pb::TranslateVideoRequest req = BackgroundSegmentedRequest(scene, background);
  auto resp = client->TranslateVideo(req);
  ASSERT_TRUE(resp.ok()) << resp.status();
  std::vector<Image> masks;
  for (const Image& f : scene) masks.push_back(*MaskByBackground(f, {background, 30}));
  ExpectStatesNear(resp->states(), InProcess(masks, {}).states);
}

TEST_F(ServerTest, NumRefsDefaultsToFiveAndZeroRunsWithoutContext) {
  Start();
  auto client = Client();
  const auto& video = bundle_.videos[1];
  pb::TranslateVideoRequest req = VideoRequest(video);
  auto unset = client->TranslateVideo(req);
  ASSERT_TRUE(unset.ok()) << unset.status();
  EXPECT_EQ(unset->num_refs(), 5u);
  req.mutable_options()->set_num_refs(0);
  auto zero = client->TranslateVideo(req);
  ASSERT_TRUE(zero.ok()) << zero.status();
  EXPECT_EQ(zero->num_refs(), 0u);
  TranslateOptions o;
  o.num_refs = 0;
  ExpectStatesNear(zero->states(), InProcess(video, o).states);
}

TEST_F(ServerTest, ConcurrentRequestsAreBatchedAndEachGetsItsOwnAnswer) {
  ServerOptions opts = Options();
  opts.batcher.workers = 1;
  opts.batcher.max_delay = std::chrono::milliseconds(20);
  Start(opts);
  auto client = Client();
  constexpr int kThreads = 8;
  std::vector<std::vector<RobotState>> want(kThreads);
  for (int t = 0; t < kThreads; ++t) want[t] = InProcess(bundle_.videos[size_t(t % 6)], {}).states;
  std::vector<std::thread> threads;
  std::atomic<int> failures{0};
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 3; ++i) {
        auto resp = client->TranslateVideo(VideoRequest(bundle_.videos[size_t(t % 6)]));
        if (!resp.ok()) {
          ++failures;
          continue;
        }
        for (int f = 0; f < resp->states_size(); ++f) {
          if (std::abs(resp->states(f).x() - want[t][size_t(f)][0]) > 1e-5) ++failures;
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  const std::string m = Metrics();
  EXPECT_EQ(Metric(m, R"(vicx_requests_total{code="OK",method="TranslateVideo"})"), 24);
  // Some engine call carried more than one request's window.
  const double calls = Metric(m, "vicx_model_batch_windows_count");
  EXPECT_GT(calls, 0);
  EXPECT_LT(calls, 24);
}

// Streams `video` 7 frames a message with N = 5; the states in arrival order, and how many
// response messages carried them.
void StreamVideo(TranslatorClient& client, const std::vector<Image>& video,
                 google::protobuf::RepeatedPtrField<pb::RobotState>* states, int* messages) {
  auto ctx = client.NewContext();
  auto stream = client.stub()->TranslateStream(ctx.get());
  for (size_t i = 0; i < video.size(); i += 7) {
    pb::TranslateStreamRequest msg;
    if (i == 0) msg.mutable_options()->set_num_refs(5);
    for (size_t j = i; j < std::min(video.size(), i + 7); ++j) {
      *msg.add_frames() = *EncodeFrame(video[j], pb::IMAGE_ENCODING_PNG);
    }
    ASSERT_TRUE(stream->Write(msg));
  }
  ASSERT_TRUE(stream->WritesDone());
  pb::TranslateStreamResponse resp;
  *messages = 0;
  while (stream->Read(&resp)) {
    EXPECT_EQ(int(resp.first_frame()), states->size());
    for (const auto& s : resp.states()) *states->Add() = s;
    ++*messages;
  }
  ASSERT_TRUE(stream->Finish().ok());
}

TEST_F(ServerTest, StreamingEqualsTheWholeVideoAndArrivesWindowByWindow) {
  Start();
  auto client = Client();
  const std::vector<Image> video = LongVideo(80, 64);
  auto whole = client->TranslateVideo(VideoRequest(video));
  ASSERT_TRUE(whole.ok()) << whole.status();
  google::protobuf::RepeatedPtrField<pb::RobotState> states;
  int messages = 0;
  StreamVideo(*client, video, &states, &messages);
  EXPECT_GT(messages, 2);  // 80 frames = 4 windows of 25 overlapping by 5
  ASSERT_EQ(states.size(), 80);
  for (int i = 0; i < 80; ++i) {
    EXPECT_NEAR(states[i].x(), whole->states(i).x(), 1e-5) << i;
    EXPECT_NEAR(states[i].z(), whole->states(i).z(), 1e-5) << i;
    EXPECT_NEAR(states[i].gripper(), whole->states(i).gripper(), 1e-5) << i;
  }
}

TEST_F(ServerTest, AGatedModelIsGatedInBothCallsAndHasItsOwnId) {
  const std::vector<Image> video = LongVideo(80, 64);
  TranslateOptions o;
  o.keep_refs = true;
  const Translation plain = InProcess(video, o);
  std::vector<double> sim;
  for (const auto& fh : plain.refs) sim.push_back(calib::MeanSimilarity(fh));
  std::sort(sim.begin(), sim.end());
  const std::string plain_id = ModelIdOnDisk();
  calib::Calibration c;
  // A quarter of the frames below zero_similarity: those also get re-ranked references.
  c.gate = {true, sim[sim.size() / 4], sim[3 * sim.size() / 4], "test", 20};
  ASSERT_LT(c.gate.zero_similarity, c.gate.full_similarity);
  calib::SetCalibratedStore(**ReferenceStore::Open(bundle_.store_dir), &c);
  ASSERT_TRUE(calib::WriteCalibration(bundle_.model_dir, c).ok());

  Start();
  auto client = Client();
  pb::TranslateVideoRequest with_refs = VideoRequest(video);
  with_refs.mutable_options()->set_return_refs(true);
  auto whole = client->TranslateVideo(with_refs);
  ASSERT_TRUE(whole.ok()) << whole.status();
  const Translation gated = InProcess(video, o);  // the model on disk, gated
  ExpectStatesNear(whole->states(), gated.states);
  // TranslateVideo returns the references the model used (re-ranked for the strangest
  // frames); RetrieveRefs the nearest.
  const size_t strangest =
      size_t(std::min_element(plain.refs.begin(), plain.refs.end(),
                              [](const auto& a, const auto& b) {
                                return calib::MeanSimilarity(a) < calib::MeanSimilarity(b);
                              }) -
             plain.refs.begin());
  ASSERT_EQ(whole->refs_size(), int(video.size()));
  pb::RetrieveRefsRequest near;
  *near.add_frames() = *EncodeFrame(video[strangest], pb::IMAGE_ENCODING_PNG);
  near.set_k(5);
  auto nearest = client->RetrieveRefs(near);
  ASSERT_TRUE(nearest.ok()) << nearest.status();
  ASSERT_EQ(nearest->results(0).refs_size(), 5);
  bool reranked = false;  // else this frame could not tell the two calls apart
  for (int j = 0; j < 5; ++j) {
    const Hit& p = plain.refs[strangest][size_t(j)];
    const Hit& g = gated.refs[strangest][size_t(j)];
    reranked |= p.shard != g.shard || p.row != g.row;
    EXPECT_EQ(nearest->results(0).refs(j).ref_id(), uint64_t(p.shard) << 32 | p.row) << j;
    EXPECT_EQ(whole->refs(int(strangest)).refs(j).ref_id(), uint64_t(g.shard) << 32 | g.row) << j;
  }
  EXPECT_TRUE(reranked);
  int moved = 0;
  for (size_t i = 0; i < video.size(); ++i) moved += gated.states[i] != plain.states[i];
  EXPECT_GT(moved, 20);
  google::protobuf::RepeatedPtrField<pb::RobotState> states;
  int messages = 0;
  StreamVideo(*client, video, &states, &messages);
  ExpectStatesNear(states, gated.states);

  EXPECT_EQ(whole->model_id(), ModelIdOnDisk());
  EXPECT_NE(whole->model_id(), plain_id);
}

// The head reads each frame's own pixels, in the whole-video call and in the stream (which must
// keep every frame until its state goes out). This head finds the lowest arm pixels anywhere in
// the frame and reads the opening from how many arm pixels the crop above them holds.
TEST_F(ServerTest, AModelsGripperHeadReadsEveryFrameInBothCalls) {
  const std::vector<Image> video = LongVideo(80, 64);
  const Translation plain = InProcess(video, TranslateOptions());
  const std::string plain_id = ModelIdOnDisk();
  calib::Calibration c;
  calib::GripperHead& h = c.gripper;
  h.enabled = true;
  h.image_width = h.image_height = 64;
  h.camera = {0, 0, 0, 32, 0, 0, 0, 32, 0, 0, 0, 1};  // every point: the frame's centre
  h.search_half_width = h.search_above = 32;
  h.search_below = 31;
  h.weights.assign(size_t(h.crop_width) * h.crop_height, 0.002f);
  h.bias = 0.1;
  ASSERT_TRUE(calib::WriteCalibration(bundle_.model_dir, c).ok());

  Start();
  auto client = Client();
  auto whole = client->TranslateVideo(VideoRequest(video));
  ASSERT_TRUE(whole.ok()) << whole.status();
  const Translation headed = InProcess(video, TranslateOptions());
  ExpectStatesNear(whole->states(), headed.states);
  std::set<float> openings;
  for (size_t i = 0; i < video.size(); ++i) {
    for (int d = 0; d < 3; ++d) EXPECT_EQ(headed.states[i][d], plain.states[i][d]) << i;
    EXPECT_GT(headed.states[i][3], 0.1f) << i;  // arm found, and some in the crop
    openings.insert(headed.states[i][3]);
  }
  EXPECT_GE(openings.size(), 3u);  // read from each frame, not one value for all
  google::protobuf::RepeatedPtrField<pb::RobotState> states;
  int messages = 0;
  StreamVideo(*client, video, &states, &messages);
  EXPECT_GT(messages, 1);
  ExpectStatesNear(states, headed.states);

  EXPECT_EQ(whole->model_id(), ModelIdOnDisk());
  EXPECT_NE(whole->model_id(), plain_id);
}

TEST_F(ServerTest, RetrieveRefsByFramesAndByEmbeddings) {
  Start();
  auto client = Client();
  pb::RetrieveRefsRequest req;
  *req.add_frames() = *EncodeFrame(bundle_.videos[1][10], pb::IMAGE_ENCODING_PNG);
  req.set_k(3);
  auto by_frames = client->RetrieveRefs(req);
  ASSERT_TRUE(by_frames.ok()) << by_frames.status();
  ASSERT_EQ(by_frames->results_size(), 1);
  ASSERT_EQ(by_frames->results(0).refs_size(), 3);
  const auto& top = by_frames->results(0).refs(0);
  EXPECT_EQ(top.episode(), "ep1");
  EXPECT_EQ(top.frame_index(), 10u);
  EXPECT_EQ(top.task(), "drawer-open");
  EXPECT_NEAR(top.score(), 1.0, 1e-4);
  EXPECT_GE(top.score(), by_frames->results(0).refs(2).score());

  req.mutable_options()->add_exclude_episodes("ep1");
  auto excluded = client->RetrieveRefs(req);
  ASSERT_TRUE(excluded.ok());
  for (const auto& r : excluded->results(0).refs()) EXPECT_NE(r.episode(), "ep1");

  auto enc = MakeEncoder("silhouette");
  ASSERT_TRUE(enc.ok());
  ImageFeatures f;
  ASSERT_TRUE((*enc)->Encode(bundle_.videos[1][10], &f).ok());
  pb::RetrieveRefsRequest by_emb;
  by_emb.set_k(3);
  auto* e = by_emb.add_embeddings();
  for (float v : f.global) e->add_values(v);
  auto emb = client->RetrieveRefs(by_emb);
  ASSERT_TRUE(emb.ok()) << emb.status();
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(emb->results(0).refs(i).ref_id(), by_frames->results(0).refs(i).ref_id());
  }
}

TEST_F(ServerTest, GetInfoDescribesModelStoreAndLimits) {
  Start();
  auto info = Client()->GetInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->model().window(), 25u);
  EXPECT_EQ(info->model().max_refs(), 5u);
  EXPECT_EQ(info->model().hidden(), 16u);
  EXPECT_TRUE(absl::StartsWith(info->model().encoder_id(), "silhouette"));
  EXPECT_EQ(info->store().entries(), uint64_t(testing::kTinyEpisodes * testing::kTinyFrames));
  EXPECT_EQ(info->store().shard_entries_size(), 2);
  EXPECT_EQ(info->store().episodes(), uint32_t(testing::kTinyEpisodes));
  EXPECT_EQ(info->max_frames(), 512u);
  EXPECT_FALSE(info->server_version().empty());
}

TEST_F(ServerTest, HealthIsServingAfterLoadAndNotServingWhileDraining) {
  Start();
  auto client = Client();
  ASSERT_TRUE(client->WaitForServing(std::chrono::seconds(5)).ok());
  server_->BeginDrain();
  const absl::Status st = client->WaitForServing(std::chrono::milliseconds(200));
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(std::string(st.message()).find("NOT_SERVING"), std::string::npos) << st;
  // Draining still serves: load balancers move traffic away, nothing is dropped.
  EXPECT_TRUE(client->TranslateVideo(VideoRequest(bundle_.videos[0])).ok());
}

TEST_F(ServerTest, AFailedLoadNeverServes) {
  ServerOptions o = Options();
  o.bundle.model_dir = JoinPath(root_, "no-such-model");
  auto s = VicxServer::Start(o);
  ASSERT_TRUE(s.ok()) << s.status();
  server_ = std::move(*s);
  const absl::Status loaded = server_->WaitLoaded();
  EXPECT_FALSE(loaded.ok());
  EXPECT_NE(std::string(loaded.message()).find("no-such-model"), std::string::npos) << loaded;
  auto client = Client();
  EXPECT_EQ(client->WaitForServing(std::chrono::milliseconds(200)).code(),
            absl::StatusCode::kUnavailable);
  auto resp = client->TranslateVideo(VideoRequest(bundle_.videos[0]));
  EXPECT_EQ(resp.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(std::string(resp.status().message()).find("loading"), std::string::npos);
}

TEST_F(ServerTest, TheClientRetriesUnavailableOnlyWithBackoff) {
  ServerOptions o = Options();
  o.bundle.model_dir = JoinPath(root_, "no-such-model");  // never loads: UNAVAILABLE
  auto s = VicxServer::Start(o);
  ASSERT_TRUE(s.ok()) << s.status();
  server_ = std::move(*s);
  EXPECT_FALSE(server_->WaitLoaded().ok());
  ClientOptions co;
  co.address = absl::StrCat("127.0.0.1:", server_->port());
  co.max_attempts = 3;
  co.initial_backoff = std::chrono::milliseconds(20);
  auto client = TranslatorClient::Connect(co);
  ASSERT_TRUE(client.ok());
  EXPECT_EQ((*client)->GetInfo().status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(Metric(Metrics(), R"(vicx_requests_total{code="UNAVAILABLE",method="GetInfo"})"), 3);

  Start();  // a loaded server: an invalid request is answered once, never retried
  co.address = absl::StrCat("127.0.0.1:", server_->port());
  auto loaded = TranslatorClient::Connect(co);
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ((*loaded)->TranslateVideo(pb::TranslateVideoRequest()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      Metric(Metrics(), R"(vicx_requests_total{code="INVALID_ARGUMENT",method="TranslateVideo"})"),
      1);
}

TEST_F(ServerTest, MetricsAreServedAsPrometheusText) {
  Start();
  auto client = Client();
  ASSERT_TRUE(client->TranslateVideo(VideoRequest(bundle_.videos[0])).ok());
  pb::TranslateVideoRequest bad;
  EXPECT_FALSE(client->TranslateVideo(bad).ok());
  const std::string m = Metrics();
  EXPECT_EQ(Metric(m, R"(vicx_requests_total{code="OK",method="TranslateVideo"})"), 1) << m;
  EXPECT_EQ(Metric(m, R"(vicx_requests_total{code="INVALID_ARGUMENT",method="TranslateVideo"})"),
            1);
  EXPECT_EQ(Metric(m, "vicx_store_entries"), 180);
  EXPECT_EQ(Metric(m, "vicx_store_shards"), 2);
  EXPECT_EQ(Metric(m, "vicx_requests_in_flight"), 0);
  for (const char* stage : {"decode", "encode", "retrieve", "queue", "model", "total"}) {
    EXPECT_EQ(Metric(m, absl::StrCat(R"(vicx_stage_seconds_count{stage=")", stage, R"("})")), 1)
        << stage;
  }
  EXPECT_NE(m.find(R"(vicx_stage_seconds_bucket{stage="model",le="0.001"})"), std::string::npos);
  EXPECT_EQ(Metric(m, "vicx_model_batch_windows_count"), 1);
  EXPECT_NE(m.find("vicx_model_info{model_id=\""), std::string::npos);
}

// A video long enough (PNG decoding alone takes a while) that a short deadline passes mid-way.
pb::TranslateVideoRequest SlowRequest() { return VideoRequest(LongVideo(500, 256)); }

TEST_F(ServerTest, DeadlineExceededStopsTheWork) {
  Start();
  auto client = Client();
  const pb::TranslateVideoRequest req = SlowRequest();
  // A deadline can run out before the call even reaches the handler (sending 500 frames under
  // ASan takes a while): then nothing is recorded, and a longer deadline is tried, each still far
  // shorter than the work.
  std::string m;
  for (int ms : {30, 100, 300}) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(ms));
    pb::TranslateVideoResponse resp;
    EXPECT_EQ(client->stub()->TranslateVideo(&ctx, req, &resp).error_code(),
              grpc::StatusCode::DEADLINE_EXCEEDED);
    // The server gives up at its next check and never reaches the model.
    for (int i = 0; i < 250; ++i) {
      m = Metrics();
      if (Metric(m, R"(vicx_requests_total{code="DEADLINE_EXCEEDED",method="TranslateVideo"})") ==
              1 ||
          (i > 25 && Metric(m, "vicx_requests_in_flight") == 0)) {
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (Metric(m, R"(vicx_requests_total{code="DEADLINE_EXCEEDED",method="TranslateVideo"})") == 1)
      break;
  }
  EXPECT_EQ(Metric(m, R"(vicx_requests_total{code="DEADLINE_EXCEEDED",method="TranslateVideo"})"),
            1)
      << m;
  EXPECT_EQ(Metric(m, R"(vicx_stage_seconds_count{stage="model"})"), -1);  // never observed
}

TEST_F(ServerTest, ACancelledCallStopsTheWork) {
  Start();
  auto client = Client();
  const pb::TranslateVideoRequest req = SlowRequest();
  grpc::ClientContext ctx;
  std::thread canceller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    ctx.TryCancel();
  });
  pb::TranslateVideoResponse resp;
  EXPECT_EQ(client->stub()->TranslateVideo(&ctx, req, &resp).error_code(),
            grpc::StatusCode::CANCELLED);
  canceller.join();
  std::string m;
  for (int i = 0; i < 500; ++i) {
    m = Metrics();
    if (Metric(m, R"(vicx_requests_total{code="CANCELLED",method="TranslateVideo"})") == 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(Metric(m, R"(vicx_requests_total{code="CANCELLED",method="TranslateVideo"})"), 1) << m;
  EXPECT_EQ(Metric(m, R"(vicx_stage_seconds_count{stage="model"})"), -1);
}

TEST_F(ServerTest, RequestsBeyondTheLimitAreResourceExhausted) {
  ServerOptions o = Options();
  o.service.max_in_flight = 1;
  Start(o);
  auto client = Client();
  absl::Status slow;
  std::thread t([&] { slow = client->TranslateVideo(SlowRequest()).status(); });
  while (Metric(Metrics(), "vicx_requests_in_flight") != 1) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  auto second = client->GetInfo();
  EXPECT_EQ(second.status().code(), absl::StatusCode::kResourceExhausted) << second.status();
  EXPECT_NE(std::string(second.status().message()).find("limit of 1"), std::string::npos);
  t.join();
  EXPECT_TRUE(slow.ok()) << slow;
}

// A client that sends one message and then nothing, never half-closing and with a generous
// deadline of its own. What the server ends such a stream with, and after how long.
struct QuietStream {
  std::unique_ptr<grpc::ClientContext> ctx;
  std::unique_ptr<grpc::ClientReaderWriter<pb::TranslateStreamRequest, pb::TranslateStreamResponse>>
      stream;
};
QuietStream OpenQuietStream(TranslatorClient& client, const Image& frame) {
  QuietStream q;
  q.ctx = client.NewContext();
  q.ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  q.stream = client.stub()->TranslateStream(q.ctx.get());
  pb::TranslateStreamRequest msg;
  *msg.add_frames() = *EncodeFrame(frame, pb::IMAGE_ENCODING_PNG);
  q.stream->Write(msg);  // refused streams may already be closed
  return q;
}
grpc::Status AwaitEnd(QuietStream& q) {
  pb::TranslateStreamResponse resp;
  while (q.stream->Read(&resp)) {
  }
  return q.stream->Finish();
}

TEST_F(ServerTest, AQuietStreamEndsAtTheIdleLimitAndFreesItsSlot) {
  ServerOptions o = Options();
  o.service.max_in_flight = 1;
  o.service.stream_idle_time = std::chrono::milliseconds(300);
  Start(o);
  auto client = Client();
  const auto t0 = std::chrono::steady_clock::now();
  QuietStream q = OpenQuietStream(*client, bundle_.videos[0][0]);
  const grpc::Status st = AwaitEnd(q);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << st.error_message();
  EXPECT_NE(st.error_message().find("idle limit"), std::string::npos) << st.error_message();
  EXPECT_GE(s, 0.3);
  EXPECT_LT(s, 10.0) << "ended by the server, not the client's 60 s";
  // Its slot (the only one) is free again.
  for (int i = 0; i < 50 && Metric(Metrics(), "vicx_requests_in_flight") != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  auto r = client->TranslateVideo(VideoRequest(LongVideo(10, 64)));
  EXPECT_TRUE(r.ok()) << r.status();
}

TEST_F(ServerTest, TheRequestCapEndsAStreamThatKeepsSending) {
  ServerOptions o = Options();
  o.service.max_request_time = std::chrono::milliseconds(1000);
  o.service.stream_idle_time = std::chrono::milliseconds(5000);
  Start(o);
  auto client = Client();
  auto ctx = client->NewContext();
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto stream = client->stub()->TranslateStream(ctx.get());
  const auto t0 = std::chrono::steady_clock::now();
  pb::TranslateStreamRequest msg;
  *msg.add_frames() = *EncodeFrame(bundle_.videos[0][0], pb::IMAGE_ENCODING_PNG);
  // A frame every 100 ms, well within the idle limit, for as long as the server takes them.
  while (stream->Write(msg) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  pb::TranslateStreamResponse resp;
  while (stream->Read(&resp)) {
  }
  const grpc::Status st = stream->Finish();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << st.error_message();
  EXPECT_GE(s, 0.9);
  EXPECT_LT(s, 10.0);
}

TEST_F(ServerTest, ABurstOfQuietStreamsDoesNotLockOutTranslateVideo) {
  ServerOptions o = Options();
  o.service.max_in_flight = 3;
  o.service.stream_idle_time = std::chrono::milliseconds(500);
  Start(o);
  auto client = Client();
  std::vector<QuietStream> quiet;
  for (int i = 0; i < 8; ++i) quiet.push_back(OpenQuietStream(*client, bundle_.videos[0][0]));
  // While they hold the slots a TranslateVideo is refused; within about the idle limit it is
  // served.
  const auto t0 = std::chrono::steady_clock::now();
  absl::StatusOr<pb::TranslateVideoResponse> r;
  do {
    r = client->TranslateVideo(VideoRequest(LongVideo(10, 64)));
    if (!r.ok()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  } while (!r.ok() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LT(s, 10.0);
  for (QuietStream& q : quiet) {
    const grpc::Status st = AwaitEnd(q);
    EXPECT_TRUE(st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED ||
                st.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED)
        << st.error_code() << " " << st.error_message();
  }
}

// Each pixel of `img` as a 2 x 2 block: area averaging it back to the original size is exact.
Image Doubled(const Image& img) {
  Image out(2 * img.width, 2 * img.height, 3);
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      std::copy_n(img.row(y / 2) + 3 * (x / 2), 3, out.row(y) + 3 * x);
    }
  }
  return out;
}

// Frames larger than --frame-side are shrunk as they are decoded: frames of twice the side
// translate as the originals do, whole and streamed.
TEST_F(ServerTest, FramesLargerThanTheFrameSideAreShrunkAsTheyAreDecoded) {
  ServerOptions o = Options();
  o.service.frame_side = 64;
  Start(o);
  auto client = Client();
  const std::vector<Image> video = LongVideo(40, 64);
  std::vector<Image> large;
  for (const Image& f : video) large.push_back(Doubled(f));
  auto small = client->TranslateVideo(VideoRequest(video));
  auto big = client->TranslateVideo(VideoRequest(large));
  ASSERT_TRUE(small.ok() && big.ok()) << small.status() << big.status();
  ASSERT_EQ(big->states_size(), 40);
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(big->states(i).x(), small->states(i).x()) << i;
    EXPECT_EQ(big->states(i).z(), small->states(i).z()) << i;
  }
  google::protobuf::RepeatedPtrField<pb::RobotState> streamed;
  int messages = 0;
  StreamVideo(*client, large, &streamed, &messages);
  ASSERT_EQ(streamed.size(), 40);
  for (int i = 0; i < 40; ++i) EXPECT_NEAR(streamed[i].y(), small->states(i).y(), 1e-5) << i;
}

// A small request of large frames is refused before anything is decoded once what its frames
// would take exceeds the budget; what others hold is given back when they end.
TEST_F(ServerTest, RequestsPastTheDecodedFramesBudgetAreRefused) {
  ServerOptions o = Options();
  o.service.max_decoded_bytes = 4 << 20;
  Start(o);
  auto client = Client();
  // 512 x 512 black frames: 768 KiB decoded each, 147 KiB once shrunk to 224; 40 of them need
  // about 6.5 MiB, 140 KiB on the wire.
  pb::TranslateVideoRequest big;
  const pb::Frame black = *EncodeFrame(Image(512, 512, 3), pb::IMAGE_ENCODING_PNG);
  for (int i = 0; i < 40; ++i) *big.add_frames() = black;
  EXPECT_LT(big.ByteSizeLong(), 200u << 10);
  auto refused = client->TranslateVideo(big);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted) << refused.status();
  EXPECT_NE(refused.status().message().find("--max-decoded-mb"), absl::string_view::npos)
      << refused.status();
  const std::string m = Metrics();
  EXPECT_LE(Metric(m, R"(vicx_stage_seconds_count{stage="decode"})"), 0) << "nothing decoded";
  // Within the budget the same frames are served, again and again (nothing is kept held).
  big.mutable_frames()->DeleteSubrange(10, 30);
  for (int i = 0; i < 3; ++i) {
    auto ok = client->TranslateVideo(big);
    EXPECT_TRUE(ok.ok()) << ok.status();
  }
}

TEST_F(ServerTest, MessagesOverTheSizeLimitAreRefused) {
  ServerOptions o = Options();
  o.max_message_bytes = 256 << 10;
  Start(o);
  pb::TranslateVideoRequest req;
  for (int i = 0; i < 30; ++i) {  // 30 raw 64x64 frames = 360 KiB
    *req.add_frames() = *EncodeFrame(bundle_.videos[0][size_t(i)], pb::IMAGE_ENCODING_RAW_RGB8);
  }
  EXPECT_EQ(Client()->TranslateVideo(req).status().code(), absl::StatusCode::kResourceExhausted);
  // Refused by gRPC before it was parsed: our handler never saw it, nothing was decoded.
  const std::string m = Metrics();
  EXPECT_LE(Metric(m, R"(vicx_stage_seconds_count{stage="decode"})"), 0);
  EXPECT_LE(Metric(m, R"(vicx_requests_total{code="OK",method="TranslateVideo"})"), 0);
}

TEST_F(ServerTest, BearerTokenIsRequiredWhenConfigured) {
  ServerOptions o = Options();
  o.service.auth_tokens = {"s3cret-token"};
  Start(o);
  const auto req = VideoRequest(bundle_.videos[0]);
  EXPECT_EQ(Client()->TranslateVideo(req).status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(Client("wrong")->TranslateVideo(req).status().code(),
            absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(Client("wrong")->GetInfo().status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_TRUE(Client("s3cret-token")->TranslateVideo(req).ok());
  // Health needs no token: probes are not clients.
  EXPECT_TRUE(Client()->WaitForServing(std::chrono::seconds(5)).ok());
}

// Two clients, each with its own token: one that keeps more requests in flight than its share is
// refused past the share, while the other is still served.
TEST_F(ServerTest, OneClientCannotTakeMoreThanItsShareOfTheSlots) {
  ServerOptions o = Options();
  o.service.auth_tokens = {"alpha-token", "beta-token"};
  o.service.max_in_flight = 4;
  o.service.max_in_flight_per_client = 2;
  Start(o);
  auto greedy = Client("alpha-token");
  std::vector<std::thread> slow;
  std::vector<absl::Status> slow_status(2);
  for (int i = 0; i < 2; ++i) {
    slow.emplace_back(
        [&, i] { slow_status[size_t(i)] = greedy->TranslateVideo(SlowRequest()).status(); });
  }
  while (Metric(Metrics(), "vicx_requests_in_flight") != 2) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  auto third = greedy->GetInfo();
  EXPECT_EQ(third.status().code(), absl::StatusCode::kResourceExhausted) << third.status();
  EXPECT_NE(std::string(third.status().message()).find("this client (token #1) has its share of 2"),
            std::string::npos)
      << third.status();
  // The other client is served meanwhile (2 of the 4 slots are still free).
  auto other = Client("beta-token")->TranslateVideo(VideoRequest(bundle_.videos[0]));
  EXPECT_TRUE(other.ok()) << other.status();
  for (auto& t : slow) t.join();
  for (const absl::Status& st : slow_status) EXPECT_TRUE(st.ok()) << st;
  EXPECT_TRUE(greedy->GetInfo().ok()) << "its share is free again";
}

TEST_F(ServerTest, TlsWithASelfSignedCertificate) {
  const std::string cert = JoinPath(root_, "cert.pem"), key = JoinPath(root_, "key.pem");
  const std::string cmd =
      absl::StrCat(OPENSSL_BIN, " req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost",
                   " -addext subjectAltName=DNS:localhost,IP:127.0.0.1 -keyout ", key, " -out ",
                   cert, " > /dev/null 2>&1");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  ServerOptions o = Options();
  o.tls_cert_file = cert;
  o.tls_key_file = key;
  Start(o);
  auto tls = Client("", cert);
  auto info = tls->GetInfo();
  EXPECT_TRUE(info.ok()) << info.status();
  EXPECT_TRUE(tls->TranslateVideo(VideoRequest(bundle_.videos[0])).ok());
  // A plaintext client cannot talk to it.
  EXPECT_EQ(Client()->GetInfo().status().code(), absl::StatusCode::kUnavailable);
}

TEST_F(ServerTest, BadTlsOrListenOptionsFailAtStart) {
  ServerOptions o = Options();
  o.tls_cert_file = JoinPath(root_, "missing.pem");
  auto s = VicxServer::Start(o);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.status().message()).find("--tls-cert/--tls-key"), std::string::npos);
  o.tls_key_file = JoinPath(root_, "missing-key.pem");
  EXPECT_NE(std::string(VicxServer::Start(o).status().message()).find("--tls-cert"),
            std::string::npos);
  ServerOptions bad = Options();
  bad.listen = "256.1.1.1:99999";
  EXPECT_FALSE(VicxServer::Start(bad).ok());
}

struct BadCase {
  std::string what;
  std::function<void(pb::TranslateVideoRequest*)> mutate;
  absl::StatusCode code;
  std::string needle;
};

TEST_F(ServerTest, MalformedTranslateRequestsNameTheFieldAndFrame) {
  Start();
  auto client = Client();
  const Image frame = bundle_.videos[0][0];
  const Image small = TinyArmFrame(0, 0, 30, 32);
  const std::vector<BadCase> cases = {
      {"no frames", [](pb::TranslateVideoRequest* r) { r->clear_frames(); },
       absl::StatusCode::kInvalidArgument, "frames: the video has no frames"},
      {"too many frames",
       [&](pb::TranslateVideoRequest* r) {
         for (int i = 0; i < 513; ++i)
           *r->add_frames() = *EncodeFrame(small, pb::IMAGE_ENCODING_PNG);
       },
       absl::StatusCode::kInvalidArgument, "at most 512"},
      {"unknown input kind",
       [](pb::TranslateVideoRequest* r) {
         r->mutable_options()->set_input_kind(static_cast<pb::InputKind>(9));
       },
       absl::StatusCode::kInvalidArgument, "options.input_kind: unknown value 9"},
      {"full scene without a segmentation method",
       [](pb::TranslateVideoRequest* r) {
         r->mutable_options()->set_input_kind(pb::INPUT_KIND_FULL_SCENE);
       },
       absl::StatusCode::kInvalidArgument, "options.segmentation.method"},
      {"full scene with a background of another size",
       [&](pb::TranslateVideoRequest* r) {
         r->mutable_options()->set_input_kind(pb::INPUT_KIND_FULL_SCENE);
         auto* seg = r->mutable_options()->mutable_segmentation();
         seg->set_method(pb::Segmentation::METHOD_BACKGROUND);
         *seg->mutable_background() = *EncodeFrame(small, pb::IMAGE_ENCODING_PNG);
       },
       absl::StatusCode::kInvalidArgument, "frames[0]: background: is 32x32"},
      {"colour key without colours",
       [](pb::TranslateVideoRequest* r) {
         r->mutable_options()->set_input_kind(pb::INPUT_KIND_FULL_SCENE);
         r->mutable_options()->mutable_segmentation()->set_method(
             pb::Segmentation::METHOD_COLOR_KEY);
       },
       absl::StatusCode::kInvalidArgument, "options.segmentation.key_colors_rgb"},
      {"num_refs too large",
       [](pb::TranslateVideoRequest* r) { r->mutable_options()->set_num_refs(6); },
       absl::StatusCode::kInvalidArgument, "options.num_refs: 6 is outside 0..5"},
      {"empty excluded episode",
       [](pb::TranslateVideoRequest* r) { r->mutable_options()->add_exclude_episodes(""); },
       absl::StatusCode::kInvalidArgument, "options.exclude_episodes[0]"},
      {"mixed resolutions",
       [&](pb::TranslateVideoRequest* r) {
         *r->add_frames() = *EncodeFrame(small, pb::IMAGE_ENCODING_PNG);
       },
       absl::StatusCode::kInvalidArgument, "frames[3]: is 32x32 but frames[0] is 64x64"},
      {"undecodable PNG",
       [](pb::TranslateVideoRequest* r) {
         r->mutable_frames(1)->set_data("\x89PNG\r\n\x1a\nnope");
       },
       absl::StatusCode::kInvalidArgument, "frames[1].data"},
      {"unknown encoding",
       [](pb::TranslateVideoRequest* r) {
         r->mutable_frames(2)->set_encoding(static_cast<pb::ImageEncoding>(42));
       },
       absl::StatusCode::kInvalidArgument, "frames[2].encoding: unknown value 42"},
      {"raw size mismatch",
       [&](pb::TranslateVideoRequest* r) {
         *r->mutable_frames(0) = *EncodeFrame(frame, pb::IMAGE_ENCODING_RAW_RGB8);
         r->mutable_frames(0)->set_height(63);
       },
       absl::StatusCode::kInvalidArgument, "frames[0].data"},
  };
  for (const BadCase& c : cases) {
    pb::TranslateVideoRequest req = VideoRequest({frame, frame, frame});
    c.mutate(&req);
    auto resp = client->TranslateVideo(req);
    ASSERT_FALSE(resp.ok()) << c.what;
    EXPECT_EQ(resp.status().code(), c.code) << c.what << ": " << resp.status();
    EXPECT_NE(std::string(resp.status().message()).find(c.needle), std::string::npos)
        << c.what << ": " << resp.status();
  }
  // The server is unharmed.
  EXPECT_TRUE(client->TranslateVideo(VideoRequest({frame})).ok());
}

// With --encode-threads N a request's frames are decoded in N runs as well: the answer is the
// one-thread answer, and of several bad frames the first is named, as on one thread.
TEST_F(ServerTest, FramesDecodedOnSeveralThreadsNameTheFirstBadFrame) {
  ServerOptions o = Options();
  o.service.encode_threads = 3;
  Start(std::move(o));
  auto client = Client();
  const std::vector<Image>& video = bundle_.videos[2];
  auto good = client->TranslateVideo(VideoRequest(video));
  ASSERT_TRUE(good.ok()) << good.status();
  ExpectStatesNear(good->states(), InProcess(video, {}).states);
  ASSERT_GE(video.size(), 9u);
  pb::TranslateVideoRequest bad = VideoRequest(video);
  for (int i : {int(video.size()) - 1, 7, 4}) {
    bad.mutable_frames(i)->set_data("\x89PNG\r\n\x1a\nnope");
  }
  auto resp = client->TranslateVideo(bad);
  ASSERT_FALSE(resp.ok());
  EXPECT_EQ(resp.status().code(), absl::StatusCode::kInvalidArgument) << resp.status();
  EXPECT_NE(std::string(resp.status().message()).find("frames[4].data"), std::string::npos)
      << resp.status();
}

TEST_F(ServerTest, MalformedRetrieveRequestsNameTheField) {
  Start();
  auto client = Client();
  const pb::Frame frame = *EncodeFrame(bundle_.videos[0][0], pb::IMAGE_ENCODING_PNG);
  auto code_and = [&](const pb::RetrieveRefsRequest& r, absl::StatusCode code,
                      const std::string& needle) {
    auto resp = client->RetrieveRefs(r);
    ASSERT_FALSE(resp.ok()) << needle;
    EXPECT_EQ(resp.status().code(), code) << resp.status();
    EXPECT_NE(std::string(resp.status().message()).find(needle), std::string::npos)
        << resp.status();
  };
  pb::RetrieveRefsRequest none;
  code_and(none, absl::StatusCode::kInvalidArgument, "send exactly one");
  pb::RetrieveRefsRequest both;
  *both.add_frames() = frame;
  both.add_embeddings()->add_values(1);
  code_and(both, absl::StatusCode::kInvalidArgument, "send exactly one");
  pb::RetrieveRefsRequest big_k;
  *big_k.add_frames() = frame;
  big_k.set_k(65);
  code_and(big_k, absl::StatusCode::kInvalidArgument, "k: 65 is outside 1..64");
  pb::RetrieveRefsRequest short_emb;
  short_emb.add_embeddings()->add_values(1);
  code_and(short_emb, absl::StatusCode::kInvalidArgument, "embeddings[0].values: 1 values");
  pb::RetrieveRefsRequest unnormalised;
  auto* e = unnormalised.add_embeddings();
  for (int i = 0; i < 256; ++i) e->add_values(1);
  code_and(unnormalised, absl::StatusCode::kInvalidArgument, "must be L2-normalised");
  pb::RetrieveRefsRequest nan;
  auto* n = nan.add_embeddings();
  for (int i = 0; i < 256; ++i) n->add_values(i == 3 ? NAN : 0.0625f);
  code_and(nan, absl::StatusCode::kInvalidArgument, "not finite");
}

TEST_F(ServerTest, HotReloadSwapsTheModelWithoutDroppingRequests) {
  Start();
  auto client = Client();
  const auto req = VideoRequest(bundle_.videos[3]);
  auto before = client->TranslateVideo(req);
  ASSERT_TRUE(before.ok());

  // A slow request in flight while the model is replaced and reloaded finishes on the old one.
  absl::StatusOr<pb::TranslateVideoResponse> in_flight;
  std::thread t([&] { in_flight = client->TranslateVideo(SlowRequest()); });
  while (Metric(Metrics(), "vicx_requests_in_flight") < 1) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(testing::WriteTinyModel(bundle_.model_dir, bundle_.store_dir, 99).ok());
  auto reloaded = client->Reload();
  ASSERT_TRUE(reloaded.ok()) << reloaded.status();
  EXPECT_NE(reloaded->model_id(), before->model_id());
  t.join();
  ASSERT_TRUE(in_flight.ok()) << in_flight.status();
  EXPECT_EQ(in_flight->model_id(), before->model_id());

  auto after = client->TranslateVideo(req);
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->model_id(), reloaded->model_id());
  EXPECT_NE(after->states(0).x(), before->states(0).x());

  // A reload that fails validation keeps the current model serving and says why.
  ASSERT_TRUE(WriteFileAtomic(JoinPath(bundle_.model_dir, "model.json"), "{").ok());
  auto failed = client->Reload();
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(std::string(failed.status().message()).find("still serving"), std::string::npos)
      << failed.status();
  auto still = client->TranslateVideo(req);
  ASSERT_TRUE(still.ok()) << still.status();
  EXPECT_EQ(still->model_id(), reloaded->model_id());
  const std::string m = Metrics();
  EXPECT_EQ(Metric(m, R"(vicx_reloads_total{result="failed"})"), 1);
  EXPECT_EQ(Metric(m, R"(vicx_reloads_total{result="ok"})"), 2);  // the initial load, then one
}

// A store that went bad on disk (a flipped byte, a shard cut short; each a new file renamed over
// the old one, as a copy tool leaves it) is refused on reload while the loaded store keeps
// serving, and a server started on it never reports SERVING.
TEST_F(ServerTest, ACorruptOrTruncatedStoreIsRefusedAndTheOldOneKeepsServing) {
  Start();
  auto client = Client();
  const auto req = VideoRequest(bundle_.videos[0]);
  auto before = client->TranslateVideo(req);
  ASSERT_TRUE(before.ok()) << before.status();
  const std::string shard = JoinPath(bundle_.store_dir, "shard-00000.bin");
  const std::string good = *ReadFile(shard);
  std::string corrupt = good;
  corrupt[corrupt.size() / 2] ^= 0x5A;
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"corrupt", corrupt}, {"truncated", good.substr(0, good.size() - 7)}};
  for (const auto& [what, bytes] : bad) {
    ASSERT_TRUE(WriteFileAtomic(shard, bytes).ok());
    auto failed = client->Reload();
    ASSERT_FALSE(failed.ok()) << what;
    EXPECT_NE(failed.status().message().find("still serving"), absl::string_view::npos)
        << what << ": " << failed.status();
    EXPECT_NE(failed.status().message().find("shard-00000.bin"), absl::string_view::npos)
        << what << ": " << failed.status();
    auto still = client->TranslateVideo(req);
    ASSERT_TRUE(still.ok()) << what << ": " << still.status();
    EXPECT_EQ(still->store_id(), before->store_id()) << what;
    EXPECT_EQ(still->states(0).x(), before->states(0).x()) << what;

    auto fresh = VicxServer::Start(Options());
    ASSERT_TRUE(fresh.ok()) << fresh.status();
    const absl::Status loaded = (*fresh)->WaitLoaded();
    EXPECT_FALSE(loaded.ok()) << what;
    EXPECT_NE(loaded.message().find("shard-00000.bin"), absl::string_view::npos) << loaded;
    ClientOptions co;
    co.address = absl::StrCat("127.0.0.1:", (*fresh)->port());
    co.max_attempts = 1;
    auto probe = TranslatorClient::Connect(co);
    ASSERT_TRUE(probe.ok());
    EXPECT_EQ((*probe)->WaitForServing(std::chrono::milliseconds(200)).code(),
              absl::StatusCode::kUnavailable)
        << what;
  }
  EXPECT_EQ(Metric(Metrics(), R"(vicx_reloads_total{result="failed"})"), 2);
}

TEST_F(ServerTest, ShutdownLetsInFlightRequestsFinish) {
  Start();
  auto client = Client();
  absl::Status slow;
  std::thread t([&] { slow = client->TranslateVideo(SlowRequest()).status(); });
  while (Metric(Metrics(), "vicx_requests_in_flight") < 1) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  server_->Shutdown(std::chrono::seconds(60));
  t.join();
  EXPECT_TRUE(slow.ok()) << slow;
}

}  // namespace
}  // namespace vicx::server
