#pragma once
// Forward kinematics of the NTU-25 skeleton and the parametric motion library behind `synth`.
#include <array>
#include <vector>

#include "common/rng.h"

namespace ne::data::synth {

constexpr int kJoints = 25;
using Vec3 = std::array<double, 3>;
using Mat3 = std::array<double, 9>;  // row-major

// Body proportions of one performer.
struct Body {
  double height = 1.0, arm = 1.0, leg = 1.0, shoulder = 1.0;  // scale factors
  double amp = 1.0, speed = 1.0, lean = 0.0;                   // style
  static Body random(Rng& rng);
};

// Local joint rotations for one frame: Euler (flex about x, twist about y, abduct about z) per
// joint, plus a root translation (metres, body frame).
struct Pose {
  std::array<Vec3, kJoints> rot{};
  Vec3 root{};
};

// Motion parameters of one sample.
struct MotionParams {
  double cycles = 2.0, phase = 0.0, amp = 1.0;
};

// Adds the pose of motion `cls` at normalised time u in [0,1] for person `person` (0 or 1),
// scaled by `weight`, into `pose`.
void add_motion(int cls, int person, double u, const MotionParams& m, double weight, Pose& pose);

// Joint positions (body frame: x right, y up, z forward) of a pose, feet on the floor (y = 0).
std::array<Vec3, kJoints> forward_kinematics(const Body& body, const Pose& pose);

}  // namespace ne::data::synth
