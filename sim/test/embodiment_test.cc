#include "sim/embodiment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <set>

#include "sim/renderer.h"
#include "sim/scene_xml.h"
#include "sim/test/test_env.h"

namespace vicx::sim {
namespace {

std::string Xml(Embodiment e) { return BuildSceneXml(StyleFor(e), SceneParts{}, 64, 64); }

// The brightness (HSV value) of an "r g b a" string.
double Value(const std::string& rgba) {
  float r = -1, g = -1, b = -1, a = -1;
  EXPECT_EQ(std::sscanf(rgba.c_str(), "%f %f %f %f", &r, &g, &b, &a), 4) << rgba;
  for (float c : {r, g, b}) {
    EXPECT_GE(c, 0.0f) << rgba;
    EXPECT_LE(c, 1.0f) << rgba;
  }
  return std::max({r, g, b});
}

TEST(Embodiment, NamesRoundTripAndBadNamesAreRefused) {
  for (Embodiment e :
       {Embodiment::kCanonical, Embodiment::kIndustrial, Embodiment::kMetaWorld,
        Embodiment::Family(0), Embodiment::Family(17), Embodiment::Family(4294967295u)}) {
    auto parsed = ParseEmbodiment(EmbodimentName(e));
    ASSERT_TRUE(parsed.ok()) << EmbodimentName(e) << ": " << parsed.status();
    EXPECT_EQ(*parsed, e);
  }
  EXPECT_EQ(EmbodimentName(Embodiment::Family(17)), "family:17");
  for (const char* bad : {"family:", "family:-1", "family:+3", "family:007", "family: 7",
                          "family:4294967296", "family:x", "family", "Family:1", ""}) {
    auto p = ParseEmbodiment(bad);
    ASSERT_FALSE(p.ok()) << bad;
    EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(p.status().message().find(bad), absl::string_view::npos) << p.status();
  }
  EXPECT_NE(ParseEmbodiment("family:x").status().message().find("0..4294967295"),
            absl::string_view::npos);
  EXPECT_TRUE(CheckSceneKind(Embodiment::Family(3), false, "--embodiment").ok());
  EXPECT_FALSE(CheckSceneKind(Embodiment::Family(3), true, "--embodiment").ok());
}

TEST(Embodiment, FamilyArmsAreSeededAndReproducible) {
  EXPECT_EQ(Xml(Embodiment::Family(5)), Xml(Embodiment::Family(5)));
  std::set<std::string> seen;
  for (uint32_t seed = 0; seed < 20; ++seed) seen.insert(Xml(Embodiment::Family(seed)));
  EXPECT_EQ(seen.size(), 20u);  // every seed its own arm
  EXPECT_EQ(seen.count(Xml(Embodiment::kCanonical)), 0u);
  EXPECT_EQ(seen.count(Xml(Embodiment::kIndustrial)), 0u);
}

TEST(Embodiment, FamilyDrawsStayInTheDocumentedRangesAndCoverThem) {
  std::set<GeomShape> link_shapes, housings, grippers;
  int mixed = 0, dark = 0, thin = 0, thick = 0;
  const int n = 400;
  for (uint32_t seed = 0; seed < n; ++seed) {
    const SceneStyle s = StyleFor(Embodiment::Family(seed));
    EXPECT_EQ(s.embodiment, Embodiment::Family(seed));
    EXPECT_GE(s.link_scale, kFamilyLinkScaleMin);
    EXPECT_LT(s.link_scale, kFamilyLinkScaleMax);
    EXPECT_GE(s.housing_scale, kFamilyHousingScaleMin);
    EXPECT_LT(s.housing_scale, kFamilyHousingScaleMax);
    EXPECT_GE(s.hand_scale, kFamilyHandScaleMin);
    EXPECT_LT(s.hand_scale, kFamilyHandScaleMax);
    EXPECT_GE(s.finger_scale, kFamilyFingerScaleMin);
    EXPECT_LT(s.finger_scale, kFamilyFingerScaleMax);
    for (const std::string* c : {&s.arm_rgba, &s.joint_rgba, &s.gripper_rgba, &s.pedestal_rgba}) {
      const double v = Value(*c);
      EXPECT_GE(v, kFamilyValueMin - 1e-3) << seed;
      EXPECT_LE(v, kFamilyValueMax + 1e-3) << seed;
    }
    dark += Value(s.arm_rgba) < 0.1;
    thin += s.link_scale < 0.8;
    thick += s.link_scale > 1.5;
    link_shapes.insert(s.link_shapes.begin(), s.link_shapes.end());
    mixed += std::set<GeomShape>(s.link_shapes.begin(), s.link_shapes.end()).size() > 1;
    housings.insert(s.housing_shape);
    grippers.insert(s.gripper_shape);
    EXPECT_NE(s.table_texture.find("name=\"table_tex\""), std::string::npos);
    EXPECT_NE(s.floor_texture.find("name=\"floor_tex\""), std::string::npos);
    EXPECT_NE(s.lights.find("<light name=\"key\""), std::string::npos);
    EXPECT_FALSE(s.headlight.empty());
  }
  EXPECT_EQ(link_shapes.size(), 3u);
  EXPECT_EQ(housings.size(), 2u);
  EXPECT_EQ(grippers.size(), 2u);
  // About a quarter mix shapes, and the range's ends are reached: near-black, thin, thick arms.
  EXPECT_GT(mixed, n / 8);
  EXPECT_GT(dark, 0);
  EXPECT_GT(thin, 0);
  EXPECT_GT(thick, 0);
}

TEST(Embodiment, FamilyArmsShareThePhysicsStepByStep) {
  for (const char* task : {"reach", "basketball"}) {
    auto c = MakeEnv(task, Embodiment::kCanonical);
    std::vector<std::unique_ptr<Env>> arms;
    for (uint32_t seed : {1u, 2u, 3u}) arms.push_back(MakeEnv(task, Embodiment::Family(seed)));
    c->Reset(5);
    for (auto& a : arms) a->Reset(5);
    for (int s = 0; s < 120; ++s) {
      const Action act = c->ExpertAction();
      c->Step(act);
      for (auto& a : arms) {
        ASSERT_EQ(a->ExpertAction(), act) << task << " step " << s;
        a->Step(act);
        ASSERT_EQ(a->model()->nq, c->model()->nq);
        ASSERT_EQ(std::memcmp(a->data()->qpos, c->data()->qpos, sizeof(double) * c->model()->nq), 0)
            << task << " step " << s;
      }
    }
  }
}

TEST(Embodiment, FamilyArmsLookDifferentAndTheirMaskIsExact) {
  RenderOptions ro;
  ro.width = 64;
  ro.height = 64;
  std::vector<Frame> frames;
  for (Embodiment e : {Embodiment::kCanonical, Embodiment::Family(1), Embodiment::Family(4)}) {
    auto env = MakeEnv("reach", e);
    ASSERT_NE(env, nullptr);
    env->Reset(0);
    auto r = Renderer::Create(env->model(), ro);
    ASSERT_TRUE(r.ok()) << r.status();
    Frame f;
    ASSERT_TRUE((*r)->Render(env->model(), env->data(), &f).ok());
    int robot = 0;
    for (uint8_t m : f.mask.pixels) robot += m != 0;
    EXPECT_GT(robot, 64 * 64 / 50) << EmbodimentName(e);
    frames.push_back(std::move(f));
  }
  EXPECT_NE(frames[0].rgb.pixels, frames[1].rgb.pixels);
  EXPECT_NE(frames[1].rgb.pixels, frames[2].rgb.pixels);
  EXPECT_NE(frames[0].mask.pixels, frames[1].mask.pixels);  // other link shapes and sizes
}

}  // namespace
}  // namespace vicx::sim
