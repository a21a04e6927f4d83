#include "data/synth_motion.h"

#include <algorithm>
#include <cmath>

namespace ne::data::synth {
namespace {

// Joint ids (0-based NTU numbering).
enum J {
  SB = 0, SM, NECK, HEAD, LS, LE, LW, LH, RS, RE, RW, RH, LHIP, LK, LA, LF, RHIP, RK, RA, RF, SS, LHT, LT, RHT, RT
};

// Rest pose (metres), standing, arms down; x right (+x = performer's left side), y up, z forward.
const Vec3 kRest[kJoints] = {
    {0, 1.00, 0},      {0, 1.22, 0},      {0, 1.55, 0},      {0, 1.70, 0.02},   {0.18, 1.45, 0},
    {0.21, 1.17, 0},   {0.22, 0.93, 0},   {0.22, 0.86, 0.01}, {-0.18, 1.45, 0},  {-0.21, 1.17, 0},
    {-0.22, 0.93, 0},  {-0.22, 0.86, 0.01}, {0.10, 0.98, 0},  {0.11, 0.53, 0},   {0.11, 0.08, 0},
    {0.11, 0.03, 0.11}, {-0.10, 0.98, 0}, {-0.11, 0.53, 0},  {-0.11, 0.08, 0},  {-0.11, 0.03, 0.11},
    {0, 1.45, 0},      {0.22, 0.79, 0.02}, {0.20, 0.87, 0.05}, {-0.22, 0.79, 0.02}, {-0.20, 0.87, 0.05}};

// Kinematic tree rooted at the base of the spine.
const int kParent[kJoints] = {-1, SB, SS, NECK, SS, LS, LE, LW, SS, RS, RE, RW, SB, LHIP, LK, LA,
                              SB, RHIP, RK, RA, SM, LH, LH, RH, RH};
// Children must come after parents in this order.
const int kOrder[kJoints] = {SB, SM, SS, NECK, HEAD, LS, LE, LW, LH, LHT, LT, RS, RE, RW, RH, RHT, RT,
                             LHIP, LK, LA, LF, RHIP, RK, RA, RF};

Mat3 mul(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[i * 3 + j] += a[i * 3 + k] * b[k * 3 + j];
  return r;
}
Vec3 apply(const Mat3& m, const Vec3& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}
Mat3 rot_x(double a) { double c = std::cos(a), s = std::sin(a); return {1, 0, 0, 0, c, -s, 0, s, c}; }
Mat3 rot_y(double a) { double c = std::cos(a), s = std::sin(a); return {c, 0, s, 0, 1, 0, -s, 0, c}; }
Mat3 rot_z(double a) { double c = std::cos(a), s = std::sin(a); return {c, -s, 0, s, c, 0, 0, 0, 1}; }
// flex > 0 swings a downward limb forward (+z); abduct > 0 swings it towards +x.
Mat3 local_rot(const Vec3& e) { return mul(rot_y(e[1]), mul(rot_z(e[2]), rot_x(-e[0]))); }

double pos(double x) { return x > 0 ? x : 0; }

}  // namespace

Body Body::random(Rng& rng) {
  Body b;
  b.height = rng.uniform(0.85, 1.12);
  b.arm = rng.uniform(0.9, 1.1);
  b.leg = rng.uniform(0.9, 1.1);
  b.shoulder = rng.uniform(0.85, 1.15);
  b.amp = rng.uniform(0.8, 1.2);
  b.speed = rng.uniform(0.8, 1.25);
  b.lean = rng.uniform(-0.12, 0.12);
  return b;
}

void add_motion(int cls, int person, double u, const MotionParams& m, double w, Pose& p) {
  const double ph = 2 * M_PI * m.cycles * u + m.phase;
  const double s = std::sin(ph), c = std::cos(ph);
  const double half = 0.5 * (1 - std::cos(ph));  // 0..1 bump per cycle
  const double a = m.amp * w;
  auto& r = p.rot;
  switch (cls) {
    case 0:  // wave right hand: arm raised sideways, forearm sways
      r[RS][2] += -a * 2.5; r[RE][2] += -a * (0.3 + 0.6 * s); break;
    case 1:  // wave left hand
      r[LS][2] += a * 2.5; r[LE][2] += a * (0.3 + 0.6 * s); break;
    case 2:  // punch right: arm forward, elbow extends and bends, torso twists
      r[RS][0] += a * 1.45; r[RE][0] += a * 1.5 * (1 - pos(s)); r[SM][1] += -a * 0.25 * pos(s);
      r[LS][0] += a * 0.8; r[LE][0] += a * 1.6; break;
    case 3:  // kick right: hip flexes forward, knee extends at the top
      r[RHIP][0] += a * 1.2 * pos(s); r[RK][0] += -a * 0.9 * pos(c); r[LS][2] += a * 0.3; r[RS][2] += -a * 0.3; break;
    case 4:  // squat: hips and knees bend, arms forward for balance
      r[LHIP][0] += a * 1.3 * half; r[RHIP][0] += a * 1.3 * half; r[LK][0] += -a * 2.2 * half;
      r[RK][0] += -a * 2.2 * half; r[LA][0] += a * 0.8 * half; r[RA][0] += a * 0.8 * half;
      r[SM][0] += a * 0.3 * half; r[LS][0] += a * 1.3 * half; r[RS][0] += a * 1.3 * half; break;
    case 5:  // bow: the trunk bends forward and comes back
      r[SB][0] += a * 0.9 * half; r[SM][0] += a * 0.3 * half; r[NECK][0] += a * 0.3 * half; break;
    case 6:  // jump: knees load, body rises, arms swing up
      r[LK][0] += -a * 0.9 * pos(-s); r[RK][0] += -a * 0.9 * pos(-s); r[LHIP][0] += a * 0.5 * pos(-s);
      r[RHIP][0] += a * 0.5 * pos(-s); p.root[1] += a * 0.28 * pos(s); r[LS][0] += a * 1.8 * pos(s);
      r[RS][0] += a * 1.8 * pos(s); break;
    case 7:  // clap: both arms forward, hands meet and part
      r[LS][0] += a * 1.3; r[RS][0] += a * 1.3; r[LS][1] += -a * (0.35 + 0.35 * s);
      r[RS][1] += a * (0.35 + 0.35 * s); r[LE][0] += a * 0.5; r[RE][0] += a * 0.5; break;
    case 8:  // raise both arms overhead and lower them
      r[LS][2] += a * 2.8 * half; r[RS][2] += -a * 2.8 * half; break;
    case 9:  // march in place: alternating knees up, arms swing opposite
      r[LHIP][0] += a * 1.0 * pos(s); r[LK][0] += -a * 1.3 * pos(s); r[RHIP][0] += a * 1.0 * pos(-s);
      r[RK][0] += -a * 1.3 * pos(-s); r[LS][0] += -a * 0.5 * s; r[RS][0] += a * 0.5 * s; break;
    case 10:  // handshake (two persons): right arms forward, hands pump up and down
      r[RS][0] += a * 0.9; r[RE][0] += a * (0.6 + 0.25 * s); r[SB][0] += a * 0.1; break;
    case 11:  // push (two persons): person 0 pushes with both arms, person 1 is pushed back
      if (person == 0) {
        r[LS][0] += a * 1.4; r[RS][0] += a * 1.4; r[LE][0] += a * 1.4 * (1 - u); r[RE][0] += a * 1.4 * (1 - u);
        r[SB][0] += a * 0.25 * u; p.root[2] += a * 0.25 * u;
      } else {
        r[SB][0] += -a * 0.3 * u; p.root[2] += -a * 0.45 * u * u; r[LS][0] += a * 0.6; r[RS][0] += a * 0.6;
      }
      break;
    case 12:  // nod head
      r[NECK][0] += a * 0.45 * pos(s); r[HEAD][0] += a * 0.2 * s; break;
    case 13:  // side bend
      r[SM][2] += a * 0.45 * s; r[SB][2] += a * 0.2 * s; r[LS][2] += a * 0.3; r[RS][2] += -a * 0.3; break;
    case 14:  // throw overhand with the right arm
      r[RS][0] += a * (1.0 + 1.5 * s); r[RE][0] += a * 1.2 * pos(c); r[SM][1] += -a * 0.35 * s; r[LS][0] += a * 0.6; break;
    case 15:  // hug (two persons): arms wrap around the other, persons lean in
      r[LS][0] += a * 1.2; r[RS][0] += a * 1.2; r[LS][1] += -a * 0.6 * half; r[RS][1] += a * 0.6 * half;
      r[LE][1] += -a * 0.8 * half; r[RE][1] += a * 0.8 * half; r[SB][0] += a * 0.2 * half; p.root[2] += a * 0.2 * u;
      break;
    default: break;
  }
}

std::array<Vec3, kJoints> forward_kinematics(const Body& b, const Pose& pose) {
  std::array<Vec3, kJoints> out{};
  std::array<Mat3, kJoints> world{};
  for (int j : kOrder) {
    Vec3 e = pose.rot[j];
    if (j == SB) e[0] += b.lean;
    Mat3 local = local_rot(e);
    int par = kParent[j];
    if (par < 0) {
      world[j] = local;
      out[j] = {kRest[j][0] * b.shoulder, kRest[j][1] * b.height * b.leg, kRest[j][2]};
      continue;
    }
    Vec3 off = {kRest[j][0] - kRest[par][0], kRest[j][1] - kRest[par][1], kRest[j][2] - kRest[par][2]};
    const bool arm = (j >= LE && j <= LH) || (j >= RE && j <= RH) || j >= LHT;
    const bool leg = j >= LK && j <= RF && j != RHIP;
    double scale = b.height * (arm ? b.arm : leg ? b.leg : 1.0);
    Vec3 o = {off[0] * (j == LS || j == RS || j == LHIP || j == RHIP ? b.shoulder : 1.0) * scale, off[1] * scale,
              off[2] * scale};
    world[j] = mul(world[par], local);
    Vec3 d = apply(world[par], o);
    out[j] = {out[par][0] + d[0], out[par][1] + d[1], out[par][2] + d[2]};
  }
  // Feet on the floor, then the motion's root translation (a jump lifts the whole body).
  double lowest = 1e9;
  for (int j : {LA, LF, RA, RF}) lowest = std::min(lowest, out[j][1]);
  for (auto& v : out) {
    v[0] += pose.root[0];
    v[1] += pose.root[1] - lowest;
    v[2] += pose.root[2];
  }
  return out;
}

}  // namespace ne::data::synth
