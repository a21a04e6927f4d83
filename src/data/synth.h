#pragma once
// The built-in synthetic dataset: procedurally generated NTU-layout skeleton actions (25 joints,
// metres, 1-2 persons) that need no download. Deterministic for a seed.
//
// Each sample = class (a parametric motion driven by forward kinematics on the NTU skeleton)
// x subject (limb lengths, height, style) x camera view (yaw) x repetition, with random speed,
// amplitude, phase, idle lead-in/out, fidgeting of the other joints, an optional weak
// "distractor" motion from another class, sensor jitter, dropped frames and variable length.
// Sequences are centred like the NTU pipeline (joint 2 of actor 1 in the first frame at the
// origin) and zero-padded at the end to max_frames.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace ne::data {

struct SynthOptions {
  int classes = 12;          // 2..16 distinct motions (the first 12 include 2 two-person classes)
  int subjects = 10;         // performers; xsub trains on odd ids, tests on even ids
  int views = 3;             // cameras at yaw -45, 0, +45 deg (more: evenly spread); xview tests on view 1
  int reps = 3;              // repetitions per (class, subject, view)
  int max_frames = 120;      // T of the stored arrays
  int min_length = 48;       // sequence length range in frames, before dropped frames
  int max_length = 120;
  double jitter = 0.012;     // sensor noise sd in metres
  double drop_prob = 0.04;   // per-frame probability that the sensor dropped the frame
  double distractor_prob = 0.35;  // probability of mixing in a weak motion of another class
  double fidget = 0.12;      // amplitude (rad) of random low-frequency motion of all joints
  int persons = 2;           // M stored: 2 (NTU layout) or 1 (actor 1 only: half the compute)
  std::string benchmark = "xsub";  // xsub | xview
  std::uint64_t seed = 1;

  void validate() const;  // throws ConfigError
  // the keys a run config's "synth" section sets (common/config_fields.h)
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("seed", s.seed), v("classes", s.classes), v("subjects", s.subjects), v("views", s.views), v("reps", s.reps),
        v("frames", s.max_frames), v("min_length", s.min_length), v("max_length", s.max_length), v("jitter", s.jitter),
        v("drop_prob", s.drop_prob), v("distractor_prob", s.distractor_prob), v("fidget", s.fidget),
        v("benchmark", s.benchmark), v("persons", s.persons);
  }
};

std::vector<std::string> synth_class_names();  // all 16, in class-id order
bool synth_class_two_person(int cls);

// One sequence in (C=3, T, V=25, M=2) layout, already centred and padded.
std::vector<float> synth_sequence(const SynthOptions& o, int cls, int subject, int view, int rep);

// Writes a complete dataset folder (train/test splits for o.benchmark). Returns sample counts.
std::pair<std::int64_t, std::int64_t> write_synth_dataset(const SynthOptions& o, const std::filesystem::path& out);
// The built-in synthetic dataset in data/synth (default options), generated on first use; returns
// its folder. What subcommands use when no --dataset is given.
std::string ensure_default_synth_dataset();

}  // namespace ne::data
