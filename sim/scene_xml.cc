#include "sim/scene_xml.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace vicx::sim {
namespace {

// One arm link in the facts sheet's chain: pos/quat relative to the parent, and the offset of
// the next body (where the visual segment of this link ends).
struct Link {
  const char* body;
  const char* pos;
  const char* quat;  // "" for identity
  const char* joint;
  double lo, hi;
  double mass;
  double to[3];   // child origin in this body's frame
  double radius;  // visual/colliding radius of the segment
};

constexpr Link kLinks[] = {
    {"right_l0", "0 0 0.08", "", "right_j0", -3.0503, 3.0503, 5.3, {0.081, 0.05, 0.237}, 0.075},
    {"right_l1",
     "0.081 0.05 0.237",
     "0.5 -0.5 0.5 0.5",
     "right_j1",
     -3.8,
     -0.5,
     4.5,
     {0, -0.14, 0.1425},
     0.068},
    {"right_l2",
     "0 -0.14 0.1425",
     "0.7071 0.7071 0 0",
     "right_j2",
     -3.0426,
     3.0426,
     1.7,
     {0, -0.042, 0.26},
     0.06},
    {"right_l3",
     "0 -0.042 0.26",
     "0.7071 -0.7071 0 0",
     "right_j3",
     -3.0439,
     3.0439,
     2.5,
     {0, -0.125, -0.1265},
     0.056},
    {"right_l4",
     "0 -0.125 -0.1265",
     "0.7071 0.7071 0 0",
     "right_j4",
     -2.9761,
     2.9761,
     1.1,
     {0, 0.031, 0.275},
     0.05},
    {"right_l5",
     "0 0.031 0.275",
     "0.7071 -0.7071 0 0",
     "right_j5",
     -2.9761,
     2.9761,
     1.6,
     {0, -0.11, 0.1053},
     0.046},
    {"right_l6",
     "0 -0.11 0.1053",
     "0.0616 0.0616 -0.7044 0.7044",
     "right_j6",
     -4.7124,
     4.7124,
     0.35,
     {0, 0, 0.0245},
     0.042},
};

std::string Quat(const char* q) { return *q ? absl::StrCat(" quat=\"", q, "\"") : ""; }

const char* ShapeName(GeomShape g) {
  switch (g) {
    case GeomShape::kCapsule:
      return "capsule";
    case GeomShape::kCylinder:
      return "cylinder";
    case GeomShape::kBox:
      return "box";
  }
  return "box";
}

// Visual geoms of one segment from the body origin to `to`, in the embodiment's style.
std::string SegmentVisual(const SceneStyle& s, GeomShape link, const double to[3], double radius) {
  const double r = radius * s.link_scale, h = r * s.housing_scale;
  std::string out;
  // Joint housing at the body origin (the hinge axis is local z).
  if (s.housing_shape == GeomShape::kBox) {
    absl::StrAppendFormat(&out, R"(<geom class="vis" type="box" size="%.4f %.4f %.4f" rgba="%s"/>)",
                          h, h, h * 0.9, s.joint_rgba);
  } else {
    absl::StrAppendFormat(&out, R"(<geom class="vis" type="cylinder" size="%.4f %.4f" rgba="%s"/>)",
                          h * 1.02, h * 0.85, s.joint_rgba);
  }
  const double len = std::sqrt(to[0] * to[0] + to[1] * to[1] + to[2] * to[2]);
  if (len > 1e-6) {
    absl::StrAppendFormat(
        &out,
        R"(<geom class="vis" type="%s" fromto="0 0 0 %.4f %.4f %.4f" size="%.4f%s" rgba="%s"/>)",
        ShapeName(link), to[0], to[1], to[2], r * 0.82,
        link == GeomShape::kBox ? absl::StrFormat(" %.4f", r * 0.82) : "", s.arm_rgba);
  }
  return out;
}

// An MJCF size list: `base` times `scale`, in the shortest exact form ("0.036" at scale 1).
std::string Sizes(double scale, std::initializer_list<double> base) {
  std::string out;
  for (double b : base) absl::StrAppendFormat(&out, "%s%g", out.empty() ? "" : " ", b * scale);
  return out;
}

std::string Robot(const SceneStyle& s) {
  std::string out;
  // Root body "base" with the pedestal, as in Meta-World's xyz_base.
  absl::StrAppendFormat(&out, R"(
<body name="base" pos="0 0 0">
  <inertial pos="0 0 0" mass="20" diaginertia="1 1 1"/>
  <body name="pedestal" pos="0 0 -0.46">
    <inertial pos="0 0 0" mass="30" diaginertia="1 1 1"/>
    <geom class="vis" type="%s" size="0.11 0.11 0.45" rgba="%s"/>
  </body>
  <body name="controller_box" pos="-0.23 0 -0.81">
    <inertial pos="0 0 0" mass="5" diaginertia="0.1 0.1 0.1"/>
    <geom class="vis" type="box" size="0.11 0.2 0.1" rgba="%s"/>
  </body>
  <body name="right_arm_base_link" pos="0 0 0">
    <inertial pos="0 0 0.04" mass="2.0" diaginertia="0.006 0.009 0.007"/>
    <geom class="vis" type="%s" pos="0 0 0.04" size="0.085 0.085 0.045" rgba="%s"/>
)",
                        ShapeName(s.housing_shape), s.pedestal_rgba, s.pedestal_rgba,
                        ShapeName(s.housing_shape), s.joint_rgba);
  int depth = 0;
  for (const Link& l : kLinks) {
    absl::StrAppendFormat(&out, R"(<body name="%s" pos="%s"%s>
<inertial pos="%.4f %.4f %.4f" mass="%.3f" diaginertia="%.4f %.4f %.4f"/>
<joint name="%s" type="hinge" axis="0 0 1" range="%.4f %.4f" damping="10" limited="true" stiffness="%.3f" springref="%.5f"/>
)",
                          l.body, l.pos, Quat(l.quat), l.to[0] / 2, l.to[1] / 2, l.to[2] / 2,
                          l.mass, l.mass * 0.01, l.mass * 0.01, l.mass * 0.005, l.joint, l.lo, l.hi,
                          kArmSpringStiffness, kArmHome[depth]);
    out += SegmentVisual(s, s.link_shapes[depth], l.to, l.radius);
    out += "\n";
    ++depth;
  }
  // right_hand (wrist flange) and the mocap-welded hand with its two-finger gripper. The hand
  // frame's local x points down when the mocap quaternion is (1, 0, 1, 0); fingers open along y.
  absl::StrAppendFormat(
      &out, R"(
<body name="right_hand" pos="0 0 0.0245" quat="0.7071 0 0 0.7071">
  <inertial pos="0 0 0.06" mass="0.3" diaginertia="0.001 0.001 0.001"/>
  <geom class="vis" type="%s" pos="0 0 0.03" size="%s" rgba="%s"/>
  <body name="hand" pos="0 0 0.12" quat="-1 0 1 0">
    <inertial pos="-0.05 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
    <site name="endEffector" pos="0 0 0" size="0.005" rgba="1 1 1 0" group="5"/>
    <geom name="hand_palm" class="grip" type="box" pos="-0.0825 0 0" size="0.0375 0.065 0.03"/>
    <geom class="vis" type="box" pos="-0.0825 0 0" size="%s" rgba="%s"/>
    <geom class="vis" type="%s" pos="-0.115 0 0" %s rgba="%s"/>
    <body name="rightclaw" pos="0 -0.05 0">
      <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
      <joint name="r_close" type="slide" axis="0 1 0" range="0 0.04" armature="100" damping="1000" limited="true"/>
      <geom class="vis" type="box" pos="-0.03 -0.006 0" size="%s" rgba="%s"/>
      <body name="rightpad" pos="0 0 0">
        <inertial pos="0 0 0" mass="0.01" diaginertia="0.00001 0.00001 0.00001"/>
        <geom name="rightpad_geom" class="pad" size="0.045 0.003 0.015" rgba="%s"/>
      </body>
      <site name="rightEndEffector" pos="0.045 0 0" size="0.005" rgba="1 0 0 0" group="5"/>
    </body>
    <body name="leftclaw" pos="0 0.05 0">
      <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
      <joint name="l_close" type="slide" axis="0 1 0" range="-0.03 0" armature="100" damping="1000" limited="true"/>
      <geom class="vis" type="box" pos="-0.03 0.006 0" size="%s" rgba="%s"/>
      <body name="leftpad" pos="0 0 0">
        <inertial pos="0 0 0" mass="0.01" diaginertia="0.00001 0.00001 0.00001"/>
        <geom name="leftpad_geom" class="pad" size="0.045 0.003 0.015" rgba="%s"/>
      </body>
      <site name="leftEndEffector" pos="0.045 0 0" size="0.005" rgba="1 0 0 0" group="5"/>
    </body>
  </body>
</body>
)",
      ShapeName(s.housing_shape), Sizes(s.hand_scale, {0.036, 0.036, 0.03}), s.joint_rgba,
      Sizes(s.hand_scale, {0.039, 0.067, 0.032}), s.gripper_rgba, ShapeName(s.gripper_shape),
      s.gripper_shape == GeomShape::kBox
          ? absl::StrCat(R"(size=")", Sizes(s.hand_scale, {0.03, 0.045, 0.045}), R"(")")
          : absl::StrCat(R"(size=")", Sizes(s.hand_scale, {0.04, 0.005}),
                         R"(" euler="0 1.5708 0")"),
      s.joint_rgba, Sizes(s.finger_scale, {0.02, 0.004, 0.014}), s.gripper_rgba, s.gripper_rgba,
      Sizes(s.finger_scale, {0.02, 0.004, 0.014}), s.gripper_rgba, s.gripper_rgba);
  for (int i = 0; i < depth; ++i) out += "</body>\n";
  out += "</body>\n</body>\n";  // right_arm_base_link, base
  return out;
}

}  // namespace

std::string BuildSceneXml(const SceneStyle& s, const SceneParts& task, int offwidth,
                          int offheight) {
  return absl::StrCat(R"(<mujoco model="vicx_)", EmbodimentName(s.embodiment), R"(">
<compiler angle="radian" inertiafromgeom="auto" autolimits="true"/>
<option timestep="0.0025" solver="Newton" iterations="50" tolerance="1e-10" jacobian="dense" cone="elliptic"/>
<size njmax="1000" nconmax="300"/>
<visual>
  <global offwidth=")",
                      offwidth, R"(" offheight=")", offheight, R"("/>
  <quality shadowsize="0"/>
  <headlight )",
                      s.headlight, R"(/>
</visual>
<default>
  <default class="vis"><geom contype="0" conaffinity="0" group="1" mass="0"/></default>
  <default class="grip"><geom contype="1" conaffinity="1" group="3" friction="1 0.005 0.0001" rgba="0 0 0 0"/></default>
  <default class="pad"><geom type="box" contype="1" conaffinity="1" group="1" friction="2 0.1 0.002" condim="4"/></default>
  <default class="obj"><geom contype="1" conaffinity="1" group="1" condim="3" friction="1 0.005 0.0001"/></default>
  <default class="objvis"><geom contype="0" conaffinity="0" group="1" mass="0"/></default>
</default>
<asset>
  )",
                      s.table_texture, "\n  ", s.floor_texture, R"(
  <material name="table_mat" texture="table_tex" texrepeat="2 2" reflectance="0"/>
  <material name="floor_mat" texture="floor_tex" texrepeat="4 4" reflectance="0"/>
  )",
                      task.assets, R"(
</asset>
<worldbody>
  )",
                      s.lights, R"(
  <geom name="floor" type="plane" pos="0 0 -0.913" size="4 4 0.1" material="floor_mat" contype="1" conaffinity="1"/>
  <body name="tablelink" pos="0 0.6 0">
    <geom name="tabletop" class="obj" type="box" pos="0 0 -0.03" size="0.7 0.4 0.03" material="table_mat"/>
    <geom class="objvis" type="box" pos="0.62 0.32 -0.47" size="0.04 0.04 0.44" rgba="0.3 0.25 0.2 1"/>
    <geom class="objvis" type="box" pos="-0.62 0.32 -0.47" size="0.04 0.04 0.44" rgba="0.3 0.25 0.2 1"/>
    <geom class="objvis" type="box" pos="0.62 -0.32 -0.47" size="0.04 0.04 0.44" rgba="0.3 0.25 0.2 1"/>
    <geom class="objvis" type="box" pos="-0.62 -0.32 -0.47" size="0.04 0.04 0.44" rgba="0.3 0.25 0.2 1"/>
  </body>
  <camera name="corner" mode="fixed" pos="-1.1 -0.4 0.6" xyaxes="-1 1 0 -0.2 -0.2 -1" fovy="45"/>
  <camera name="corner2" mode="fixed" pos="1.3 -0.2 1.1" euler="3.9 2.3 0.6" fovy="60"/>
  <camera name="corner3" mode="fixed" pos="0.9 0 1.5" euler="3.5 2.7 1" fovy="45"/>
  <camera name="corner4" mode="fixed" pos="0.75 0.075 0.7" euler="3.9 2.3 0.6" fovy="60"/>
  <body name="mocap" mocap="true" pos="0 0.6 0.2">
    <site name="mocap" size="0.01" rgba="0 1 0 0" group="5"/>
  </body>
)",
                      Robot(s), task.worldbody, R"(
</worldbody>
<equality>
  <weld body1="mocap" body2="hand" solref="0.02 1"/>
</equality>
<actuator>
  <position name="r_close_act" joint="r_close" kp="400" ctrlrange="-1 1" ctrllimited="true"/>
  <position name="l_close_act" joint="l_close" kp="400" ctrlrange="-1 1" ctrllimited="true"/>
</actuator>
)",
                      task.extra, "\n</mujoco>\n");
}

}  // namespace vicx::sim
