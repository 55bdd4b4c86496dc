#include "sim/embodiment.h"

#include <cmath>
#include <cstring>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/rng.h"
#include "core/base/status_macros.h"

namespace vicx::sim {

namespace {

constexpr char kFamilyPrefix[] = "family:";

// "r g b 1" from HSV (h in [0, 1)).
std::string HsvRgba(double h, double s, double v) {
  const double c = v * s, hp = h * 6.0, x = c * (1 - std::fabs(std::fmod(hp, 2.0) - 1));
  double r = 0, g = 0, b = 0;
  switch (int(hp) % 6) {
    case 0:
      r = c, g = x;
      break;
    case 1:
      r = x, g = c;
      break;
    case 2:
      g = c, b = x;
      break;
    case 3:
      g = x, b = c;
      break;
    case 4:
      r = x, b = c;
      break;
    default:
      r = c, b = x;
      break;
  }
  const double m = v - c;
  return absl::StrFormat("%.3f %.3f %.3f 1", r + m, g + m, b + m);
}

std::string RandomRgba(Rng& rng, double v_lo, double v_hi) {
  const double h = rng.Uniform();
  const double s = rng.Uniform();
  const double v = rng.Uniform(v_lo, v_hi);
  return HsvRgba(h, s, v);
}

std::string Rgb3(const std::string& rgba) { return rgba.substr(0, rgba.rfind(' ')); }

// A surface texture: flat with random marks, a checker or a gradient, in two related colours.
std::string RandomTexture(Rng& rng, const char* name, int size) {
  const double h = rng.Uniform();
  const double s = rng.Uniform(0.0, 0.6);
  const double v = rng.Uniform(0.15, 0.85);
  const double darker = rng.Uniform(0.6, 0.95);
  const std::string c1 = Rgb3(HsvRgba(h, s, v));
  const std::string c2 = Rgb3(HsvRgba(h, s, v * darker));
  switch (rng.NextU64() % 3) {
    case 0:
      return absl::StrFormat(
          R"(<texture name="%s" type="2d" builtin="flat" rgb1="%s" rgb2="%s" mark="random" random="0.05" markrgb="%s" width="%d" height="%d"/>)",
          name, c1, c2, c2, size, size);
    case 1:
      return absl::StrFormat(
          R"(<texture name="%s" type="2d" builtin="checker" rgb1="%s" rgb2="%s" width="%d" height="%d"/>)",
          name, c1, c2, size, size);
    default:
      return absl::StrFormat(
          R"(<texture name="%s" type="2d" builtin="gradient" rgb1="%s" rgb2="%s" width="%d" height="%d"/>)",
          name, c1, c2, size, size);
  }
}

// A key light from above at a random slant and tint, sometimes a fill light, and a headlight.
void RandomLights(Rng& rng, SceneStyle* s) {
  // One draw a statement: the order of a call's arguments is the compiler's, not the format's.
  const double kd = rng.Uniform(0.45, 0.85);
  const double warm = rng.Uniform(-0.1, 0.1);
  const double kx = rng.Uniform(-0.7, 0.7);
  const double ky = rng.Uniform(-0.7, 0.7);
  s->lights = absl::StrFormat(
      R"(<light name="key" pos="0 0.6 2.5" dir="%.3f %.3f -1" directional="true" diffuse="%.3f %.3f %.3f" specular="0.2 0.2 0.2" castshadow="false"/>)",
      kx, ky, kd + warm, kd, kd - warm);
  if (rng.Uniform() < 0.5) {
    const double fd = rng.Uniform(0.1, 0.35);
    const double fx = rng.Uniform(-0.7, 0.7);
    const double fy = rng.Uniform(-0.7, 0.7);
    absl::StrAppendFormat(&s->lights,
                          R"(
<light name="fill" pos="-1.2 1.2 1.8" dir="%.3f %.3f -1" directional="true" diffuse="%.3f %.3f %.3f" specular="0 0 0" castshadow="false"/>)",
                          fx, fy, fd, fd, fd);
  }
  const double a = rng.Uniform(0.2, 0.4);
  const double d = rng.Uniform(0.25, 0.45);
  const double sp = rng.Uniform(0, 0.15);
  s->headlight = absl::StrFormat(
      R"(ambient="%.3f %.3f %.3f" diffuse="%.3f %.3f %.3f" specular="%.3f %.3f %.3f")", a, a, a, d,
      d, d, sp, sp, sp);
}

GeomShape RandomShape(Rng& rng, bool capsule_allowed) {
  const int n = capsule_allowed ? 3 : 2;
  const int k = int(rng.NextU64() % n);
  if (!capsule_allowed) return k == 0 ? GeomShape::kCylinder : GeomShape::kBox;
  return k == 0 ? GeomShape::kCapsule : k == 1 ? GeomShape::kCylinder : GeomShape::kBox;
}

// The family's arm for `seed`. The order of the draws below is part of the format.
SceneStyle FamilyStyle(uint32_t seed) {
  Rng rng(SeedFor(seed, "embodiment-family"));
  SceneStyle s;
  s.embodiment = Embodiment::Family(seed);
  // Link shape: all capsules, all cylinders, all boxes, or each link its own.
  const int look = int(rng.NextU64() % 4);
  for (GeomShape& g : s.link_shapes) {
    const GeomShape drawn = RandomShape(rng, true);
    g = look == 0   ? GeomShape::kCapsule
        : look == 1 ? GeomShape::kCylinder
        : look == 2 ? GeomShape::kBox
                    : drawn;
  }
  s.housing_shape = RandomShape(rng, false);
  s.gripper_shape = RandomShape(rng, false);
  s.link_scale = rng.Uniform(kFamilyLinkScaleMin, kFamilyLinkScaleMax);
  s.housing_scale = rng.Uniform(kFamilyHousingScaleMin, kFamilyHousingScaleMax);
  s.hand_scale = rng.Uniform(kFamilyHandScaleMin, kFamilyHandScaleMax);
  s.finger_scale = rng.Uniform(kFamilyFingerScaleMin, kFamilyFingerScaleMax);
  s.arm_rgba = RandomRgba(rng, kFamilyValueMin, kFamilyValueMax);
  s.joint_rgba = RandomRgba(rng, kFamilyValueMin, kFamilyValueMax);
  s.gripper_rgba = RandomRgba(rng, kFamilyValueMin, kFamilyValueMax);
  s.pedestal_rgba = RandomRgba(rng, kFamilyValueMin, kFamilyValueMax);
  s.table_texture = RandomTexture(rng, "table_tex", 256);
  s.floor_texture = RandomTexture(rng, "floor_tex", 512);
  RandomLights(rng, &s);
  return s;
}

}  // namespace

std::string EmbodimentName(Embodiment e) {
  switch (e.kind) {
    case EmbodimentKind::kCanonical:
      return "canonical";
    case EmbodimentKind::kIndustrial:
      return "industrial";
    case EmbodimentKind::kMetaWorld:
      return "metaworld";
    case EmbodimentKind::kFamily:
      return absl::StrCat(kFamilyPrefix, e.family_seed);
  }
  return "canonical";
}

absl::StatusOr<Embodiment> ParseEmbodiment(const std::string& name) {
  for (Embodiment e : {Embodiment::kCanonical, Embodiment::kIndustrial, Embodiment::kMetaWorld}) {
    if (name == EmbodimentName(e)) return e;
  }
  if (absl::StartsWith(name, kFamilyPrefix)) {
    const std::string digits = name.substr(std::strlen(kFamilyPrefix));
    uint32_t seed = 0;
    // Digits only (SimpleAtoi would take "+7" or " 7"), so each arm has exactly one name.
    const bool digits_only = !digits.empty() && digits.size() <= 10 &&
                             digits.find_first_not_of("0123456789") == std::string::npos &&
                             (digits.size() == 1 || digits[0] != '0');
    if (!digits_only || !absl::SimpleAtoi(digits, &seed)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "embodiment '", name, "': the family's SEED is a decimal number in 0..4294967295"));
    }
    return Embodiment::Family(seed);
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown embodiment '", name, "' (known: canonical, industrial, metaworld, family:SEED)"));
}

absl::Status CheckSceneKind(Embodiment e, bool metaworld_scenes, const std::string& flag) {
  if (metaworld_scenes && e != Embodiment::kMetaWorld) {
    return absl::InvalidArgumentError(absl::StrCat(
        flag, ": '", EmbodimentName(e),
        "' is drawn in our own scenes; Meta-World's scenes (--scene-dir) draw their own arm: "
        "use metaworld, or leave ",
        flag, " out"));
  }
  if (!metaworld_scenes && e == Embodiment::kMetaWorld) {
    return absl::InvalidArgumentError(absl::StrCat(
        flag, ": 'metaworld' is the arm of Meta-World's own scene files: give --scene-dir"));
  }
  return absl::OkStatus();
}

Embodiment DefaultEmbodiment(bool metaworld_scenes) {
  return metaworld_scenes ? Embodiment::kMetaWorld : Embodiment::kCanonical;
}

absl::StatusOr<Embodiment> ResolveEmbodiment(const std::string& name, bool metaworld_scenes,
                                             const std::string& flag) {
  if (name.empty()) return DefaultEmbodiment(metaworld_scenes);
  auto e = ParseEmbodiment(name);
  if (!e.ok()) return absl::InvalidArgumentError(absl::StrCat(flag, ": ", e.status().message()));
  VICX_RETURN_IF_ERROR(CheckSceneKind(*e, metaworld_scenes, flag));
  return *e;
}

SceneStyle StyleFor(Embodiment e) {
  if (e.kind == EmbodimentKind::kFamily) return FamilyStyle(e.family_seed);
  SceneStyle s;
  s.embodiment = e;
  if (e != Embodiment::kIndustrial) {
    s.arm_rgba = "0.62 0.07 0.07 1";
    s.joint_rgba = "0.12 0.12 0.12 1";
    s.gripper_rgba = "0.35 0.35 0.37 1";
    s.pedestal_rgba = "0.2 0.2 0.2 1";
    s.link_shapes.fill(GeomShape::kCapsule);
    s.housing_shape = GeomShape::kCylinder;
    s.gripper_shape = GeomShape::kCylinder;
    s.link_scale = 1.0;
    s.table_texture =
        R"(<texture name="table_tex" type="2d" builtin="flat" rgb1="0.55 0.4 0.26" rgb2="0.5 0.36 0.22" mark="random" random="0.05" markrgb="0.45 0.32 0.2" width="256" height="256"/>)";
    s.floor_texture =
        R"(<texture name="floor_tex" type="2d" builtin="checker" rgb1="0.3 0.3 0.32" rgb2="0.24 0.24 0.26" width="512" height="512"/>)";
    s.lights =
        R"(<light name="top" pos="0 0.6 2.5" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7" specular="0.2 0.2 0.2" castshadow="false"/>)";
    s.headlight = R"(ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4" specular="0.1 0.1 0.1")";
  } else {
    s.arm_rgba = "0.95 0.5 0.08 1";
    s.joint_rgba = "0.25 0.25 0.28 1";
    s.gripper_rgba = "0.18 0.18 0.2 1";
    s.pedestal_rgba = "0.35 0.35 0.3 1";
    s.link_shapes.fill(GeomShape::kBox);
    s.housing_shape = GeomShape::kBox;
    s.gripper_shape = GeomShape::kBox;
    s.link_scale = 1.25;
    s.table_texture =
        R"(<texture name="table_tex" type="2d" builtin="checker" rgb1="0.55 0.58 0.62" rgb2="0.45 0.48 0.52" width="256" height="256"/>)";
    s.floor_texture =
        R"(<texture name="floor_tex" type="2d" builtin="gradient" rgb1="0.45 0.38 0.3" rgb2="0.2 0.17 0.13" width="512" height="512"/>)";
    s.lights =
        R"(<light name="key" pos="1.2 -0.2 2.0" dir="-0.5 0.4 -1" directional="true" diffuse="0.75 0.68 0.55" specular="0.3 0.3 0.3" castshadow="false"/>
<light name="fill" pos="-1.2 1.2 1.8" dir="0.6 -0.3 -1" directional="true" diffuse="0.25 0.28 0.35" specular="0 0 0" castshadow="false"/>)";
    s.headlight = R"(ambient="0.25 0.24 0.22" diffuse="0.3 0.3 0.3" specular="0.05 0.05 0.05")";
  }
  return s;
}

}  // namespace vicx::sim
