// Robot embodiments and scene appearance.
//
// The paper's cross-embodiment experiment changes how the robot and the scene *look* while the
// kinematics and dynamics stay identical: `canonical` is a red Sawyer-style arm on a wooden
// table; `industrial` is a boxier orange arm with other table and floor textures and lighting.
// Only visual geoms differ between the two; every body carries explicit inertia and the
// colliding geoms are shared, so the same seed and actions give the same states on both.
//
// `metaworld` is Meta-World's own Sawyer, drawn from its meshes in its own scene files
// (--scene-dir): the other two exist only in our generated scenes, and it only in those files.
// Naming it apart keeps its episodes, references and runs from ever passing for canonical ones.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace vicx::sim {

enum class Embodiment { kCanonical, kIndustrial, kMetaWorld };

struct SceneStyle {
  Embodiment embodiment = Embodiment::kCanonical;
  // RGBA strings, MJCF-ready ("r g b a").
  std::string arm_rgba, joint_rgba, gripper_rgba, pedestal_rgba;
  bool boxy_links = false;    // industrial: box links, wider housings
  double link_scale = 1.0;    // visual radius multiplier
  std::string table_texture;  // MJCF <texture .../> for the table top
  std::string floor_texture;  // MJCF <texture .../> for the floor
  std::string lights;         // MJCF <light .../> elements
  std::string headlight;      // MJCF <headlight .../> attributes
};

const char* EmbodimentName(Embodiment e);
absl::StatusOr<Embodiment> ParseEmbodiment(const std::string& name);
// Our scenes' look for canonical and industrial (metaworld has no style of ours: canonical's).
SceneStyle StyleFor(Embodiment e);

// OK when `e` is drawn in the scenes chosen: Meta-World's files (metaworld_scenes) or ours.
// The error names `flag`, the option that chose `e`.
absl::Status CheckSceneKind(Embodiment e, bool metaworld_scenes, const std::string& flag);
// The scenes' own arm: canonical on our scenes, metaworld on Meta-World's.
Embodiment DefaultEmbodiment(bool metaworld_scenes);
// A flag's embodiment: empty means DefaultEmbodiment.
absl::StatusOr<Embodiment> ResolveEmbodiment(const std::string& name, bool metaworld_scenes,
                                             const std::string& flag);

}  // namespace vicx::sim
