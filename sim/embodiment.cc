#include "sim/embodiment.h"

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace vicx::sim {

const char* EmbodimentName(Embodiment e) {
  switch (e) {
    case Embodiment::kCanonical:
      return "canonical";
    case Embodiment::kIndustrial:
      return "industrial";
    case Embodiment::kMetaWorld:
      return "metaworld";
  }
  return "canonical";
}

absl::StatusOr<Embodiment> ParseEmbodiment(const std::string& name) {
  for (Embodiment e : {Embodiment::kCanonical, Embodiment::kIndustrial, Embodiment::kMetaWorld}) {
    if (name == EmbodimentName(e)) return e;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown embodiment '", name, "' (known: canonical, industrial, metaworld)"));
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
  SceneStyle s;
  s.embodiment = e;
  if (e != Embodiment::kIndustrial) {
    s.arm_rgba = "0.62 0.07 0.07 1";
    s.joint_rgba = "0.12 0.12 0.12 1";
    s.gripper_rgba = "0.35 0.35 0.37 1";
    s.pedestal_rgba = "0.2 0.2 0.2 1";
    s.boxy_links = false;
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
    s.boxy_links = true;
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
