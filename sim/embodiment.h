// Robot embodiments and scene appearance.
//
// The paper's cross-embodiment experiment changes how the robot and the scene *look* while the
// kinematics and dynamics stay identical: `canonical` is a red Sawyer-style arm on a wooden
// table; `industrial` is a boxier orange arm with other table and floor textures and lighting.
// Only visual geoms differ between arms; every body carries explicit inertia and the colliding
// geoms are shared, so the same seed and actions give the same states on every arm of ours.
//
// `family:SEED` is one arm of the embodiment family: its look drawn from the ranges below by a
// generator seeded with SEED, so that models and settings can be trained and chosen on many
// arms and measured on others (`industrial` is never one of them: it is a test arm). The draw
// is part of the data format: the same SEED gives the same arm in every build.
//
// `metaworld` is Meta-World's own Sawyer, drawn from its meshes in its own scene files
// (--scene-dir): the others exist only in our generated scenes, and it only in those files.
// Naming it apart keeps its episodes, references and runs from ever passing for canonical ones.
#pragma once

#include <array>
#include <compare>
#include <cstdint>
#include <string>

#include "absl/status/statusor.h"

namespace vicx::sim {

enum class EmbodimentKind { kCanonical, kIndustrial, kMetaWorld, kFamily };

struct Embodiment {
  EmbodimentKind kind = EmbodimentKind::kCanonical;
  uint32_t family_seed = 0;  // kFamily only; 0 for the named arms

  static const Embodiment kCanonical, kIndustrial, kMetaWorld;
  static constexpr Embodiment Family(uint32_t seed) { return {EmbodimentKind::kFamily, seed}; }
  auto operator<=>(const Embodiment&) const = default;
};

inline constexpr Embodiment Embodiment::kCanonical{EmbodimentKind::kCanonical, 0};
inline constexpr Embodiment Embodiment::kIndustrial{EmbodimentKind::kIndustrial, 0};
inline constexpr Embodiment Embodiment::kMetaWorld{EmbodimentKind::kMetaWorld, 0};

// Family seeds by role, so that no arm serves two: training data, and stores used in training,
// take arms below kFamilyValidationSeedStart; every setting is chosen on arms from there to
// kFamilyTestSeedStart; arms from kFamilyTestSeedStart on only ever measure.
inline constexpr uint32_t kFamilyValidationSeedStart = 1000000;
inline constexpr uint32_t kFamilyTestSeedStart = 2000000;

enum class GeomShape { kCapsule, kCylinder, kBox };

// The ranges the family draws from (uniform unless said). Thickness is relative to canonical.
inline constexpr double kFamilyLinkScaleMin = 0.7, kFamilyLinkScaleMax = 1.6;
inline constexpr double kFamilyHousingScaleMin = 0.85, kFamilyHousingScaleMax = 1.25;
inline constexpr double kFamilyHandScaleMin = 0.8, kFamilyHandScaleMax = 1.4;
inline constexpr double kFamilyFingerScaleMin = 0.7, kFamilyFingerScaleMax = 1.6;
// Colours are drawn in HSV; value (brightness) reaches down to near black on purpose: a dark
// arm is an arm, and what tells it from the background is the mask, not its brightness.
inline constexpr double kFamilyValueMin = 0.04, kFamilyValueMax = 1.0;

struct SceneStyle {
  Embodiment embodiment;
  // RGBA strings, MJCF-ready ("r g b a").
  std::string arm_rgba, joint_rgba, gripper_rgba, pedestal_rgba;
  // Per arm link (right_l0..l6), the shape of its segment; family arms draw them one of capsule,
  // cylinder or box for the whole arm, or each link its own ("mixed").
  std::array<GeomShape, 7> link_shapes{};
  // Joint housings, pedestal, base and flange: cylinder or box.
  GeomShape housing_shape = GeomShape::kCylinder;
  // The gripper's cover behind the fingers: cylinder or box.
  GeomShape gripper_shape = GeomShape::kCylinder;
  double link_scale = 1.0;     // visual radius multiplier of links and housings
  double housing_scale = 1.0;  // joint housings relative to their links
  double hand_scale = 1.0;     // flange, palm cover and gripper cover
  double finger_scale = 1.0;   // finger visuals (the colliding pads keep their size)
  std::string table_texture;   // MJCF <texture .../> for the table top
  std::string floor_texture;   // MJCF <texture .../> for the floor
  std::string lights;          // MJCF <light .../> elements
  std::string headlight;       // MJCF <headlight .../> attributes
};

// "canonical", "industrial", "metaworld" or "family:SEED".
std::string EmbodimentName(Embodiment e);
// Accepts the names above; SEED is decimal, 0..4294967295.
absl::StatusOr<Embodiment> ParseEmbodiment(const std::string& name);
// Our scenes' look for each arm (metaworld has no style of ours: canonical's).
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
