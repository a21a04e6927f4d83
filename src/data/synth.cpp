#include "data/synth.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/log.h"
#include "common/rng.h"
#include "data/dataset.h"
#include "data/synth_motion.h"

namespace ne::data {
namespace {

using synth::Body;
using synth::kJoints;
using synth::MotionParams;
using synth::Pose;
using synth::Vec3;

struct ClassInfo {
  const char* name;
  double cycles;     // motion cycles over a sequence
  bool two_person;
  double distance;   // metres between the two persons
};
const ClassInfo kClasses[16] = {
    {"wave right hand", 3.0, false, 0}, {"wave left hand", 3.0, false, 0}, {"punch right", 3.0, false, 0},
    {"kick right", 2.0, false, 0},      {"squat", 2.0, false, 0},          {"bow", 1.5, false, 0},
    {"jump", 2.5, false, 0},            {"clap", 4.0, false, 0},           {"raise both arms", 1.0, false, 0},
    {"march in place", 3.0, false, 0},  {"handshake", 3.0, true, 0.95},   {"push", 1.0, true, 0.75},
    {"nod head", 3.0, false, 0},        {"side bend", 2.0, false, 0},      {"throw overhand", 1.5, false, 0},
    {"hug", 1.0, true, 0.55}};

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

struct Fidget {
  double amp[kJoints][3], freq[kJoints][3], phase[kJoints][3];
  void draw(Rng& rng, double scale) {
    for (int j = 0; j < kJoints; ++j)
      for (int a = 0; a < 3; ++a) {
        amp[j][a] = scale * rng.uniform() * (j == 0 ? 0.3 : 1.0);
        freq[j][a] = rng.uniform(0.3, 1.5);
        phase[j][a] = rng.uniform(0, 2 * M_PI);
      }
  }
  void add(double u, Pose& p) const {
    for (int j = 0; j < kJoints; ++j)
      for (int a = 0; a < 3; ++a) p.rot[j][a] += amp[j][a] * std::sin(2 * M_PI * freq[j][a] * u + phase[j][a]);
  }
};

// The camera of one sequence: yaw per view plus a small random offset, slight tilt, distance and
// lateral offset (drawn in that order).
struct Camera {
  double cy, sy, ct, st, dist, lateral;
  static Camera draw(Rng& rng, const SynthOptions& o, int view) {
    double yaw = o.views == 1 ? 0.0 : (-45.0 + 90.0 * view / (o.views - 1)) * M_PI / 180.0;
    yaw += rng.uniform(-8, 8) * M_PI / 180.0;
    const double tilt = rng.uniform(-0.08, 0.08), dist = rng.uniform(2.6, 3.4), lateral = rng.uniform(-0.4, 0.4);
    return {std::cos(yaw), std::sin(yaw), std::cos(tilt), std::sin(tilt), dist, lateral};
  }
  // A point of the scene (x right, y up, z forward) in camera coordinates: yaw about the vertical
  // axis, then tilt about x, then distance.
  Vec3 see(double x, double y, double z) const {
    double xc = cy * x + sy * z, zc = -sy * x + cy * z;
    double yc = ct * y - st * zc, zz = st * y + ct * zc;
    return {xc + lateral, yc - 0.9, dist - zz};
  }
};

// With probability distractor_prob, a one-person class other than cls whose motion is mixed into
// actor 1's at a weight (set) in [0.2, 0.4); -1 otherwise.
int draw_distractor(Rng& rng, const SynthOptions& o, int cls, double& weight) {
  int distractor = -1;
  if (rng.uniform() < o.distractor_prob) {
    do distractor = static_cast<int>(rng.randint(o.classes));
    while (distractor == cls || kClasses[distractor].two_person);
    weight = rng.uniform(0.2, 0.4);
  }
  return distractor;
}

}  // namespace

void SynthOptions::validate() const {
  NE_CHECK(classes >= 2 && classes <= 16, ConfigError, "synth: --classes must be 2..16, got {}", classes);
  NE_CHECK(subjects >= 2, ConfigError, "synth: --subjects must be >= 2 (cross-subject split), got {}", subjects);
  NE_CHECK(views >= 1 && views <= 12, ConfigError, "synth: --views must be 1..12, got {}", views);
  NE_CHECK(benchmark == "xsub" || benchmark == "xview", ConfigError, "synth: --benchmark must be xsub or xview, got '{}'",
           benchmark);
  NE_CHECK(benchmark != "xview" || views >= 2, ConfigError, "synth: xview needs --views >= 2");
  NE_CHECK(reps >= 1, ConfigError, "synth: --reps must be >= 1");
  NE_CHECK(persons == 1 || persons == 2, ConfigError, "synth: --persons must be 1 or 2, got {}", persons);
  NE_CHECK(max_frames >= 8, ConfigError, "synth: --frames must be >= 8, got {}", max_frames);
  NE_CHECK(min_length >= 8 && min_length <= max_length, ConfigError,
           "synth: need 8 <= --min-length <= --max-length <= --frames, got {} / {} / {}", min_length, max_length,
           max_frames);
  NE_CHECK(max_length <= max_frames, ConfigError, "synth: --max-length {} exceeds --frames {}", max_length, max_frames);
  NE_CHECK(jitter >= 0 && drop_prob >= 0 && drop_prob < 0.5 && distractor_prob >= 0 && distractor_prob <= 1 && fidget >= 0,
           ConfigError, "synth: jitter/fidget must be >= 0, drop prob in [0, 0.5), distractor prob in [0, 1]");
}

std::vector<std::string> synth_class_names() {
  std::vector<std::string> v;
  for (const auto& c : kClasses) v.emplace_back(c.name);
  return v;
}

bool synth_class_two_person(int cls) { return kClasses[cls].two_person; }

std::vector<float> synth_sequence(const SynthOptions& o, int cls, int subject, int view, int rep) {
  const int T = o.max_frames, V = kJoints, M = 2;
  Rng subj_rng(derive_seed(o.seed, 1000 + subject));
  Body body[2];
  body[0] = Body::random(subj_rng);
  Rng rng(derive_seed(o.seed, ((static_cast<std::uint64_t>(cls) * 64 + subject) * 64 + view) * 1024 + rep));
  body[1] = Body::random(rng);
  const ClassInfo& ci = kClasses[cls];
  const int persons = ci.two_person ? 2 : 1;

  int length = static_cast<int>(o.min_length + rng.randint(o.max_length - o.min_length + 1));
  MotionParams mp[2];
  for (int p = 0; p < 2; ++p) {
    mp[p].cycles = ci.cycles * body[0].speed * rng.uniform(0.75, 1.3);
    mp[p].phase = rng.uniform(0, 0.6);
    mp[p].amp = body[p].amp * rng.uniform(0.75, 1.2);
  }
  mp[1].cycles = mp[0].cycles;
  const double act_begin = rng.uniform(0, 0.12), act_end = rng.uniform(0.88, 1.0);
  Fidget fid[2];
  fid[0].draw(rng, o.fidget);
  fid[1].draw(rng, o.fidget);
  double dweight = 0;
  const int distractor = draw_distractor(rng, o, cls, dweight);
  const Camera cam_of = Camera::draw(rng, o, view);

  // Frames the sensor delivered (dropped frames are skipped, so the motion jumps ahead).
  std::vector<int> kept;
  for (int f = 0; f < length; ++f)
    if (rng.uniform() >= o.drop_prob) kept.push_back(f);
  if (kept.size() < 2) kept = {0, length - 1};

  std::vector<float> out(static_cast<std::size_t>(3) * T * V * M, 0.f);
  auto at = [&](int c, int t, int v, int m) -> float& { return out[((static_cast<std::size_t>(c) * T + t) * V + v) * M + m]; };
  Vec3 origin{};
  for (std::size_t t = 0; t < kept.size() && static_cast<int>(t) < T; ++t) {
    const double u = kept[t] / std::max(1.0, length - 1.0);
    const double env = smoothstep((u - act_begin) / 0.08) * smoothstep((act_end - u) / 0.08);
    const double ua = std::clamp((u - act_begin) / std::max(1e-6, act_end - act_begin), 0.0, 1.0);
    for (int p = 0; p < persons; ++p) {
      Pose pose;
      synth::add_motion(cls, p, ua, mp[p], env, pose);
      if (distractor >= 0 && p == 0) synth::add_motion(distractor, 0, ua, mp[0], dweight * env, pose);
      fid[p].add(u, pose);
      auto joints = synth::forward_kinematics(body[p], pose);
      // Place the persons facing each other (two-person classes) or facing the camera.
      const double face = persons == 1 ? 0.0 : (p == 0 ? M_PI / 2 : -M_PI / 2);
      const double off = persons == 1 ? 0.0 : (p == 0 ? -ci.distance / 2 : ci.distance / 2);
      const double cf = std::cos(face), sf = std::sin(face);
      for (int v = 0; v < V; ++v) {
        Vec3 q = joints[v];
        const Vec3 cam = cam_of.see(cf * q[0] + sf * q[2] + off, q[1], -sf * q[0] + cf * q[2]);
        if (t == 0 && p == 0 && v == 1) origin = cam;  // joint 2 (middle of the spine) of actor 1
        for (int c = 0; c < 3; ++c) at(c, static_cast<int>(t), v, p) = static_cast<float>(cam[c] + o.jitter * rng.normal());
      }
      if (rng.uniform() < 0.01) {  // occasional tracking glitch on one joint
        int v = static_cast<int>(rng.randint(V));
        for (int c = 0; c < 3; ++c) at(c, static_cast<int>(t), v, p) += static_cast<float>(0.05 * rng.normal());
      }
    }
  }
  // Centre on joint 2 of actor 1 in the first frame (as the NTU pipeline does); zeros stay zero.
  const int frames = std::min<int>(static_cast<int>(kept.size()), T);
  for (int p = 0; p < persons; ++p)
    for (int t = 0; t < frames; ++t)
      for (int v = 0; v < V; ++v)
        for (int c = 0; c < 3; ++c) at(c, t, v, p) -= static_cast<float>(origin[c]);
  return out;
}

std::pair<std::int64_t, std::int64_t> write_synth_dataset(const SynthOptions& o, const std::filesystem::path& out) {
  o.validate();
  DatasetMeta meta;
  meta.name = "synth-" + o.benchmark;
  meta.num_classes = o.classes;
  auto names = synth_class_names();
  meta.class_names.assign(names.begin(), names.begin() + o.classes);
  meta.channels = 3;
  meta.max_frames = o.max_frames;
  meta.persons = o.persons;
  meta.units = "m";
  meta.benchmark = o.benchmark;
  meta.layout = ntu25_layout();
  meta.provenance = {{"generator", "noiseerasar synth"}, {"seed", o.seed},     {"classes", o.classes},
                     {"subjects", o.subjects},           {"views", o.views},   {"reps", o.reps},
                     {"min_length", o.min_length},       {"max_length", o.max_length}, {"jitter", o.jitter},
                     {"drop_prob", o.drop_prob},         {"distractor_prob", o.distractor_prob}, {"fidget", o.fidget}, {"persons", o.persons},
                     {"split_rule", o.benchmark == "xsub" ? "train: odd subject ids (1-based), test: even"
                                                          : "train: views 2..V, test: view 1 (1-based)"}};
  DatasetWriter w(out, meta);
  std::int64_t counts[2] = {0, 0};
  const char* split_names[2] = {"train", "test"};
  for (int s = 0; s < 2; ++s) {
    w.begin_split(split_names[s]);
    for (int subj = 0; subj < o.subjects; ++subj)
      for (int view = 0; view < o.views; ++view) {
        bool train = o.benchmark == "xsub" ? (subj % 2 == 0) : (view != 0);  // 0-based: subject 1 = index 0
        if (train != (s == 0)) continue;
        for (int cls = 0; cls < o.classes; ++cls)
          for (int rep = 0; rep < o.reps; ++rep) {
            auto seq = synth_sequence(o, cls, subj, view, rep);
            if (o.persons == 1) {  // keep actor 1: (C, T, V, 2) -> (C, T, V, 1)
              for (std::size_t k = 0; k < seq.size() / 2; ++k) seq[k] = seq[2 * k];
              seq.resize(seq.size() / 2);
            }
            w.add(seq.data(), cls, fmt::format("S{:03d}C{:03d}R{:03d}A{:03d}", subj + 1, view + 1, rep + 1, cls + 1));
            ++counts[s];
          }
      }
    w.end_split();
    NE_LOG_INFO("[synth] {} split: {} samples", split_names[s], counts[s]);
  }
  w.finish();
  return {counts[0], counts[1]};
}

std::string ensure_default_synth_dataset() {
  const std::string dir = "data/synth";
  if (!std::filesystem::exists(std::filesystem::path(dir) / "meta.json")) {
    NE_LOG_INFO("[synth] no dataset given: generating the built-in synthetic dataset in {}", dir);
    write_synth_dataset(SynthOptions{}, dir);
  }
  return dir;
}

}  // namespace ne::data
