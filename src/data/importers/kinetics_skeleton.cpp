#include "data/importers/kinetics_skeleton.h"

#include <algorithm>

#include <fmt/format.h>

#include "common/error.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"

namespace ne::data::import {
namespace stdfs = std::filesystem;  // not "fs": ne::fs exists, and unity batches share a scope
using Json = nlohmann::json;

namespace {

constexpr int kKineticsJoints = 18;

// One person {"pose": [x0, y0, ..., x17, y17], "score": [s0 .. s17]} into slot p of frame t
// (p < 0: checked only; persons beyond the 5th are dropped, as the feeder).
void read_person(const Json& s, const std::string& where, PoseBuffer& buf, int t, int p) {
  NE_CHECK(s.is_object(), DataError, "{}: not an object with 'pose' and 'score'", where);
  const auto pose = s.find("pose"), score = s.find("score");
  NE_CHECK(pose != s.end() && pose->is_array() && pose->size() == 2 * kKineticsJoints, DataError,
           "{}: 'pose' must hold {} numbers (x, y of {} joints), got {}", where, 2 * kKineticsJoints, kKineticsJoints,
           pose != s.end() && pose->is_array() ? std::to_string(pose->size()) : std::string("none"));
  NE_CHECK(score != s.end() && score->is_array() && score->size() == kKineticsJoints, DataError,
           "{}: 'score' must hold {} numbers, got {}", where, kKineticsJoints,
           score != s.end() && score->is_array() ? std::to_string(score->size()) : std::string("none"));
  for (int j = 0; j < kKineticsJoints; ++j) {
    const double x = finite_number((*pose)[2 * j], fmt::format("{}: pose x of joint {}", where, j));
    const double y = finite_number((*pose)[2 * j + 1], fmt::format("{}: pose y of joint {}", where, j));
    const double c = finite_number((*score)[j], fmt::format("{}: score of joint {}", where, j));
    if (p < 0) continue;
    double* q = buf.at(t, p, j);
    q[0] = x, q[1] = y, q[2] = c;
  }
}

// data[e] = {"frame_index": i, "skeleton": [...]}: its persons at row i (used directly, as the feeder).
void read_frame(const Json& f, std::size_t e, const std::string& what, PoseBuffer& buf) {
  std::string where = fmt::format("{}: data[{}]", what, e);
  NE_CHECK(f.is_object(), DataError, "{}: not an object with 'frame_index' and 'skeleton'", where);
  const auto fi = f.find("frame_index");
  NE_CHECK(fi != f.end() && fi->is_number_integer() && json::fits_integer<int>(*fi), DataError,
           "{}: 'frame_index' missing or not an integer", where);
  const int t = fi->get<int>();
  where += fmt::format(" (frame_index {})", t);
  NE_CHECK(t >= 0 && t < buf.frames(), DataError, "{}: frame_index outside 0..{} (--max-frames {})", where,
           buf.frames() - 1, buf.frames());
  const auto sk = f.find("skeleton");
  NE_CHECK(sk != f.end() && sk->is_array(), DataError, "{}: 'skeleton' missing or not a list", where);
  for (std::size_t m = 0; m < sk->size(); ++m)
    read_person((*sk)[m], fmt::format("{} person {}", where, m), buf, t, m < kPersonSlots ? static_cast<int>(m) : -1);
}

bool same(const KineticsLabel& a, const KineticsLabel& b) {
  return a.has_skeleton == b.has_skeleton && a.label == b.label && a.label_index == b.label_index;
}

// train/ or kinetics_train/ -> "train", val/ or kinetics_val/ -> "test"; an absent one: empty path.
std::vector<std::pair<std::string, stdfs::path>> split_dirs(const stdfs::path& root) {
  const char* names[2][3] = {{"train", "train", "kinetics_train"}, {"test", "val", "kinetics_val"}};
  std::vector<std::pair<std::string, stdfs::path>> out;
  for (auto& n : names) {
    const bool a = stdfs::is_directory(root / n[1]), b = stdfs::is_directory(root / n[2]);
    NE_CHECK(!(a && b), ConfigError, "--root {}: both {}/ and {}/ exist (one split folder each)", root.string(), n[1],
             n[2]);
    out.emplace_back(n[0], a ? root / n[1] : b ? root / n[2] : stdfs::path());
  }
  NE_CHECK(!out[0].second.empty() || !out[1].second.empty(), ConfigError,
           "--root {}: no split folder (train/ or kinetics_train/, val/ or kinetics_val/)", root.string());
  return out;
}

std::vector<stdfs::path> json_files(const stdfs::path& dir) {
  std::vector<stdfs::path> files;
  if (dir.empty()) return files;
  for (const auto& e : stdfs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// One import: the label files, the per-sample buffers and what was left out.
struct KineticsRun {
  const KineticsOptions& opt;
  KineticsLabels labels;
  PoseBuffer buf;
  std::vector<float> sample;
  Report rep;
  std::vector<std::string> no_skeleton, unlisted;

  explicit KineticsRun(const KineticsOptions& o)
      : opt(o), labels(read_kinetics_labels(o.labels)), buf(o.max_frames, kKineticsJoints),
        sample(static_cast<std::size_t>(3) * o.max_frames * kKineticsJoints * o.persons) {}
  bool clip(DatasetWriter& w, const stdfs::path& file);
  void write(const stdfs::path& dir, const std::vector<std::pair<std::string, stdfs::path>>& splits);
  void notes();
};

// Imports one clip file; false when it was left out (has_skeleton false, or skipped under --skip-bad).
bool KineticsRun::clip(DatasetWriter& w, const stdfs::path& file) {
  const std::string id = file.stem().string(), what = file.string();
  const auto it = labels.by_id.find(id);
  if (it != labels.by_id.end() && !it->second.has_skeleton) {
    no_skeleton.push_back(id);
    return false;
  }
  try {
    const auto c = read_kinetics_clip(file, buf);
    const bool listed = it != labels.by_id.end();
    NE_CHECK(!listed || c.label_index == it->second.label_index, DataError,
             "{}: label_index {} but the label file gives {} for '{}'", what, c.label_index, it->second.label_index, id);
    NE_CHECK(c.label_index >= 0 && c.label_index < opt.num_classes, DataError,
             "{}: sample {}: label {} outside 0..{} (--num-classes {})", what, id, c.label_index, opt.num_classes - 1,
             opt.num_classes);
    if (!c.label.empty()) labels.names.add(c.label_index, c.label, what);
    finish_poses(buf, 0.5, opt.persons, sample.data());
    w.add(sample.data(), c.label_index, id);
    if (!listed) unlisted.push_back(id);
    return true;
  } catch (const DataError& e) {
    skip_or_rethrow(e, opt.skip_bad, "prepare kinetics-skeleton", rep);
    return false;
  }
}

DatasetMeta kinetics_meta(const KineticsOptions& opt) {
  DatasetMeta meta;
  meta.name = "kinetics-skeleton";
  meta.num_classes = opt.num_classes;
  meta.channels = 3;
  meta.max_frames = opt.max_frames;
  meta.persons = opt.persons;
  meta.units = "x, y: image width/height fractions - 0.5; channel 3: OpenPose score";
  meta.coords = 2;  // the rotation augmentation turns x, y and leaves the score
  meta.benchmark = "train/val";
  meta.layout = openpose18_layout();
  std::vector<std::string> labels;
  for (const auto& l : opt.labels) labels.push_back(stdfs::absolute(l).string());
  meta.provenance = {{"importer", "prepare kinetics-skeleton"},
                     {"source", stdfs::absolute(opt.root).string()},
                     {"label_files", labels},
                     {"splits", "train/ or kinetics_train/ -> train, val/ or kinetics_val/ -> test"},
                     {"order", "sorted by clip id"},
                     {"values", "ST-GCN feeder_kinetics: x, y - 0.5, 0 where score 0; per frame top persons by "
                                "summed score (stable: ties keep file order)"}};
  return meta;
}

void KineticsRun::write(const stdfs::path& dir, const std::vector<std::pair<std::string, stdfs::path>>& splits) {
  DatasetWriter w(dir, kinetics_meta(opt));
  Report::Written written{opt.out, {}};
  for (const auto& [split, folder] : splits) {
    const auto files = json_files(folder);
    NE_LOG_INFO("[prepare kinetics-skeleton] {}: {} clips in {}", split, files.size(),
                folder.empty() ? std::string("(no folder)") : folder.string());
    w.begin_split(split);
    std::int64_t n = 0;
    for (std::size_t i = 0; i < files.size(); ++i) {
      n += clip(w, files[i]);
      if ((i + 1) % 1000 == 0) NE_LOG_INFO("[prepare kinetics-skeleton] {}: {}/{}", split, i + 1, files.size());
    }
    w.end_split();
    written.splits.emplace_back(split, n);
    if (folder.empty()) rep.warnings.push_back(fmt::format("no folder for split {}: it is empty", split));
  }
  w.finish();
  // the class names are known once every clip is read: meta.json is rewritten with them
  auto meta = DatasetMeta::load(dir);
  meta.class_names = labels.names.names(opt.num_classes);
  meta.provenance["skipped"] = rep.skipped;
  meta.provenance["has_skeleton_false"] = no_skeleton;
  meta.provenance["in_no_label_file"] = unlisted;
  meta.save(dir);
  rep.datasets.push_back(written);
}

void KineticsRun::notes() {
  if (!no_skeleton.empty())
    rep.warnings.push_back(fmt::format("{} clips left out: has_skeleton false in the label file (as the feeder): {}",
                                       no_skeleton.size(), first_names(no_skeleton)));
  if (!unlisted.empty())
    rep.warnings.push_back(fmt::format("{} clips in no label file: their own label_index used: {}", unlisted.size(),
                                       first_names(unlisted)));
  const int named = labels.names.named(opt.num_classes);
  if (named < opt.num_classes)
    rep.warnings.push_back(fmt::format("{} of {} classes have no name in the label files or clips: named class_<i>",
                                       opt.num_classes - named, opt.num_classes));
}

}  // namespace

void ClassNames::add(int index, const std::string& name, const std::string& source) {
  const auto [it, fresh] = by_index_.emplace(index, std::pair{name, source});
  NE_CHECK(fresh || it->second.first == name, DataError, "{}: class {} is named '{}' but {} names it '{}'", source,
           index, name, it->second.second, it->second.first);
}

std::vector<std::string> ClassNames::names(int num_classes) const {
  std::vector<std::string> out;
  for (int k = 0; k < num_classes; ++k) {
    const auto it = by_index_.find(k);
    out.push_back(it != by_index_.end() ? it->second.first : fmt::format("class_{}", k));
  }
  return out;
}

int ClassNames::named(int num_classes) const {
  int n = 0;
  for (const auto& [k, v] : by_index_) n += k >= 0 && k < num_classes;
  return n;
}

KineticsLabels read_kinetics_labels(const std::vector<stdfs::path>& files) {
  KineticsLabels out;
  std::map<std::string, std::string> from;  // id -> the file that listed it first
  for (const auto& f : files) {
    const std::string what = f.string();
    NE_CHECK(stdfs::is_regular_file(f), ConfigError, "--labels {}: no such file", what);
    const auto j = json::read_file(f);
    NE_CHECK(j.is_object(), DataError, "{}: expected an object {{\"<id>\": {{has_skeleton, label, label_index}}}}",
             what);
    for (const auto& [id, e] : j.items()) {
      const std::string where = fmt::format("{}: entry '{}'", what, id);
      KineticsLabel k;
      k.has_skeleton = json::get<bool>(e, "has_skeleton", where);
      k.label = json::get<std::string>(e, "label", where);
      k.label_index = json::get<int>(e, "label_index", where);
      const auto [it, fresh] = out.by_id.emplace(id, k);
      NE_CHECK(fresh || same(it->second, k), DataError, "{}: differs from its entry in {}", where, from[id]);
      from.emplace(id, what);
      out.names.add(k.label_index, k.label, where);
    }
  }
  return out;
}

KineticsClip read_kinetics_clip(const stdfs::path& file, PoseBuffer& buf) {
  const std::string what = file.string();
  KineticsClip c;
  c.id = file.stem().string();
  const auto j = json::read_file(file);
  NE_CHECK(j.is_object(), DataError, "{}: expected an object with 'data' and 'label_index'", what);
  c.label_index = json::get<int>(j, "label_index", what);
  if (j.contains("label")) c.label = json::get<std::string>(j, "label", what);
  const auto data = j.find("data");
  NE_CHECK(data != j.end() && data->is_array(), DataError, "{}: 'data' missing or not a list of frames", what);
  NE_CHECK(data->size() <= 100000, DataError, "{}: absurd frame count {}", what, data->size());
  buf.clear();
  for (std::size_t e = 0; e < data->size(); ++e) read_frame((*data)[e], e, what, buf);
  c.entries = static_cast<int>(data->size());
  return c;
}

Report import_kinetics_skeleton(const KineticsOptions& opt) {
  NE_CHECK(stdfs::is_directory(opt.root), ConfigError, "--root {}: not a folder", opt.root.string());
  NE_CHECK(opt.num_classes >= 2 && opt.num_classes <= DatasetMeta::kMaxClasses, ConfigError,
           "--num-classes must be in 2..{}, got {}", DatasetMeta::kMaxClasses, opt.num_classes);
  NE_CHECK(opt.max_frames >= 1 && opt.max_frames <= DatasetMeta::kMaxFrames, ConfigError,
           "--max-frames must be in 1..{}, got {}", DatasetMeta::kMaxFrames, opt.max_frames);
  NE_CHECK(opt.persons >= 1 && opt.persons <= kPersonSlots, ConfigError, "--persons must be in 1..{}, got {}",
           kPersonSlots, opt.persons);
  const auto splits = split_dirs(opt.root);
  KineticsRun run(opt);
  StagedDir staged(opt.out);  // written under a temp name, renamed into place at the end
  run.write(staged.temp_path(), splits);
  staged.commit();
  run.notes();
  return run.rep;
}

}  // namespace ne::data::import
