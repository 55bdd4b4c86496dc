// MJCF of our own Meta-World-like scene, assembled from primitives.
//
// The scene is generated rather than shipped as files so that every (task, embodiment) pair is
// one function call, with no asset paths to resolve at run time. The robot keeps Meta-World's
// body, joint, site and camera names (see ../shared/spec/metaworld-facts.md); only the task
// objects differ per task, and each task supplies its own <worldbody> fragment.
#pragma once

#include <string>

#include "sim/embodiment.h"

namespace vicx::sim {

// Colliding geoms: class "obj" collides with everything but the arm links; the arm links do not
// collide at all (the mocap-driven hand and fingers do the work, as in the experts).
struct SceneParts {
  std::string assets;     // extra <asset> children
  std::string worldbody;  // task objects (<body>, <site>, ...)
  std::string extra;      // extra top-level elements (<equality>, <contact>, ...)
};

// Rest posture of right_j0..6: the hand above the table centre, pointing down, elbow up. Reset
// starts here, and a weak joint spring pulls the arm's redundant (null-space) motion back to it,
// so the arm's appearance is a function of the hand pose rather than of its history.
inline constexpr double kArmHome[7] = {1.30, -1.14, 0.0, 1.74, 0.0, 0.97, 3.05};
inline constexpr double kArmSpringStiffness = 50.0;  // N m / rad

std::string BuildSceneXml(const SceneStyle& style, const SceneParts& task, int offwidth,
                          int offheight);

}  // namespace vicx::sim
