#include "data/importers/pyskl.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <fmt/ranges.h>

#include "common/error.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/mapped_file.h"
#include "common/pickle.h"
#include "common/pickle_numpy.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/generic_skeleton.h"

namespace ne::data::import {
namespace stdfs = std::filesystem;  // not "fs": ne::fs exists, and unity batches share a scope
using pickle::NdArray;
using pickle::Value;

namespace {

constexpr pickle::Fail kFail = pickle::fail_as<DataError>;

// One annotation's fields; the arrays stay in the mapped pickle.
struct Annotation {
  std::string name;
  std::int64_t label = 0;
  int persons = 0, frames = 0, joints = 0, coords = 0;  // keypoint (M, T, V, C)
  double h = 0, w = 0;                                  // img_shape, 0 when absent
  NdArray kp, score;
  bool has_score = false;
};

std::int64_t int_field(const Value& a, const char* key, const std::string& what) {
  const Value* v = a.get(key);
  NE_CHECK(v, DataError, "{}: no '{}'", what, key);
  std::int64_t i;
  NE_CHECK(pickle::as_int(*v, i), DataError, "{}: '{}' is a {}, not an integer", what, key, v->kind_name());
  return i;
}

void read_img_shape(const Value& a, Annotation& s, const std::string& what) {
  const Value* v = a.get("img_shape");
  if (!v) return;
  NE_CHECK(v->kind == Value::tuple || v->kind == Value::list, DataError, "{}: 'img_shape' is not (h, w)", what);
  NE_CHECK(v->items.size() == 2 && pickle::as_double(*v->items[0], s.h) && pickle::as_double(*v->items[1], s.w) &&
               s.h > 0 && s.w > 0,
           DataError, "{}: 'img_shape' is not two positive numbers (h, w)", what);
}

Annotation parse_annotation(const Value& a, const std::string& file, std::size_t index) {
  std::string what = fmt::format("{}: annotation {}", file, index);
  NE_CHECK(a.kind == Value::dict, DataError, "{} is a {}, not a dict", what, a.kind_name());
  Annotation s;
  const Value* dir = a.get("frame_dir");
  NE_CHECK(dir && dir->kind == Value::str, DataError, "{}: no 'frame_dir' string", what);
  s.name = dir->s;
  what = fmt::format("{}: sample '{}'", file, s.name);
  s.label = int_field(a, "label", what);
  const Value* kp = a.get("keypoint");
  NE_CHECK(kp, DataError, "{}: no 'keypoint' array", what);
  s.kp = pickle::as_ndarray(*kp, what + ": 'keypoint'", kFail);
  NE_CHECK(s.kp.shape.size() == 4 && (s.kp.shape[3] == 2 || s.kp.shape[3] == 3), DataError,
           "{}: 'keypoint' has shape {}, expected (M, T, V, 2 or 3)", what, s.kp.shape_str());
  NE_CHECK(s.kp.shape[0] >= 1 && s.kp.shape[1] >= 1 && s.kp.shape[2] >= 1 && s.kp.shape[0] <= 64 &&
               s.kp.shape[1] <= DatasetMeta::kMaxFrames && s.kp.shape[2] <= SkeletonLayout::kMaxJoints,
           DataError, "{}: 'keypoint' has an empty or absurd shape {}", what, s.kp.shape_str());
  s.persons = static_cast<int>(s.kp.shape[0]);
  s.frames = static_cast<int>(s.kp.shape[1]);
  s.joints = static_cast<int>(s.kp.shape[2]);
  s.coords = static_cast<int>(s.kp.shape[3]);
  if (a.get("total_frames")) {
    const auto t = int_field(a, "total_frames", what);
    NE_CHECK(t == s.frames, DataError, "{}: 'total_frames' is {} but 'keypoint' holds {} frames", what, t, s.frames);
  }
  if (const Value* sc = a.get("keypoint_score")) {
    s.score = pickle::as_ndarray(*sc, what + ": 'keypoint_score'", kFail);
    const std::vector<std::int64_t> mtv(s.kp.shape.begin(), s.kp.shape.end() - 1);
    NE_CHECK(s.score.shape == mtv, DataError, "{}: 'keypoint_score' has shape {}, expected (M, T, V) = ({}) as 'keypoint'",
             what, s.score.shape_str(), fmt::join(mtv, ", "));
    s.has_score = true;
  }
  read_img_shape(a, s, what);
  return s;
}

// The pyskl file's "annotations" list and "split" dict (a bare list: annotations, no splits).
struct Root {
  const Value* annotations = nullptr;
  const Value* split = nullptr;
};

Root parse_root(const Value* root, const std::string& file) {
  Root r;
  if (root->kind == Value::list) {
    r.annotations = root;
    return r;
  }
  NE_CHECK(root->kind == Value::dict, DataError, "{}: the pickled object is a {}, not a pyskl annotation dict",
           file, root->kind_name());
  r.annotations = root->get("annotations");
  NE_CHECK(r.annotations && r.annotations->kind == Value::list, DataError, "{}: no 'annotations' list", file);
  r.split = root->get("split");
  NE_CHECK(!r.split || r.split->kind == Value::dict, DataError, "{}: 'split' is not a dict", file);
  return r;
}

// (our split name, annotation indices) in the order the split lists them.
std::vector<std::pair<std::string, std::vector<std::size_t>>> pick_splits(const Root& r, const PysklOptions& opt,
                                                                          const std::string& file) {
  const auto n = r.annotations->items.size();
  if (opt.splits.empty()) {
    std::vector<std::size_t> all(n);
    std::iota(all.begin(), all.end(), std::size_t{0});
    return {{"train", all}};
  }
  NE_CHECK(opt.splits.size() <= 2, ConfigError, "--split takes at most two names (train, test), got {}",
           opt.splits.size());
  NE_CHECK(r.split, DataError, "{}: has no 'split' dict, so --split {} cannot be applied", file,
           fmt::join(opt.splits, ","));
  std::map<std::string, std::size_t> by_name;
  for (std::size_t i = 0; i < n; ++i) {
    const Value* dir = r.annotations->items[i]->get("frame_dir");
    if (dir && dir->kind == Value::str) by_name.emplace(dir->s, i);
  }
  std::vector<std::pair<std::string, std::vector<std::size_t>>> out;
  const char* ours[2] = {"train", "test"};
  for (std::size_t k = 0; k < opt.splits.size(); ++k) {
    const Value* names = r.split->get(opt.splits[k]);
    if (!names) {
      std::vector<std::string> have;
      for (const auto& [key, v] : r.split->pairs)
        if (key->kind == Value::str) have.push_back(key->s);
      throw DataError(fmt::format("{}: no split '{}' (the file has: {})", file, opt.splits[k], fmt::join(have, ", ")));
    }
    NE_CHECK(names->kind == Value::list || names->kind == Value::tuple, DataError, "{}: split '{}' is not a list",
             file, opt.splits[k]);
    std::vector<std::size_t> idx;
    for (const auto* nm : names->items) {
      NE_CHECK(nm->kind == Value::str, DataError, "{}: split '{}' holds a {}, not a sample name", file, opt.splits[k],
               nm->kind_name());
      auto it = by_name.find(nm->s);
      NE_CHECK(it != by_name.end(), DataError, "{}: split '{}' names sample '{}', which has no annotation", file,
               opt.splits[k], nm->s);
      idx.push_back(it->second);
    }
    out.emplace_back(ours[k], std::move(idx));
  }
  return out;
}

SkeletonLayout layout_for(int joints, int coords, const PysklOptions& opt) {
  if (!opt.layout.empty()) {
    const auto j = json::read_file(opt.layout);
    NE_CHECK(j.contains("skeleton"), DataError, "{}: no 'skeleton' (the generic manifest's joints/edges)",
             opt.layout.string());
    auto g = parse_skeleton(j["skeleton"], opt.layout.string());
    NE_CHECK(g.layout.num_joints == joints, DataError, "{}: the layout has {} joints but the annotations {}",
             opt.layout.string(), g.layout.num_joints, joints);
    return g.layout;
  }
  if (joints == 25 && coords == 3) return ntu25_layout();
  if (joints == 17) return layout_by_name("coco17");
  if (joints == 18) return layout_by_name("openpose18");
  throw DataError(fmt::format("{}: {} joints is not a layout known here (ntu25 3D, coco17, openpose18): give "
                              "--layout FILE.json with a 'skeleton' of joints/edges as the generic manifest has",
                              opt.ann.string(), joints));
}

std::vector<std::string> class_names(const PysklOptions& opt, std::int64_t max_label) {
  std::vector<std::string> names;
  if (!opt.classes.empty()) names = read_class_file(opt.classes);
  const std::int64_t k = opt.num_classes > 0 ? opt.num_classes : names.empty() ? max_label + 1 : names.size();
  NE_CHECK(names.empty() || static_cast<std::int64_t>(names.size()) == k, ConfigError,
           "--num-classes {} but {} holds {} names", k, opt.classes.string(), names.size());
  for (std::int64_t c = static_cast<std::int64_t>(names.size()); c < k; ++c) names.push_back(fmt::format("class {}", c));
  return names;
}

// The persons to keep, best first: by mean keypoint_score (ties: file order), else file order.
std::vector<int> rank_persons(const Annotation& s, const std::vector<float>& score, int keep) {
  std::vector<int> order(static_cast<std::size_t>(s.persons));
  std::iota(order.begin(), order.end(), 0);
  if (s.has_score) {
    const std::size_t per = static_cast<std::size_t>(s.frames) * s.joints;
    std::vector<double> mean(order.size());
    for (std::size_t m = 0; m < order.size(); ++m)
      mean[m] = std::accumulate(score.begin() + m * per, score.begin() + (m + 1) * per, 0.0) / per;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return mean[a] > mean[b]; });
  }
  if (static_cast<int>(order.size()) > keep) order.resize(keep);
  return order;
}

struct Shape {
  int T, V, C, M;  // stored (C includes the score channel)
};

// One sample into a zeroed (C, T, V, M) buffer; DataError naming the sample on NaN/Inf.
void fill(const Annotation& s, const Shape& out, const PysklOptions& opt, const std::string& file, float* dst) {
  const std::string what = fmt::format("{}: sample '{}'", file, s.name);
  const auto kp = pickle::to_float32(s.kp, what + ": 'keypoint'", kFail);
  const auto sc = s.has_score ? pickle::to_float32(s.score, what + ": 'keypoint_score'", kFail) : std::vector<float>();
  const bool norm = opt.normalize_2d && s.coords == 2;
  NE_CHECK(!norm || (s.h > 0 && s.w > 0), DataError,
           "{}: 2D keypoints without 'img_shape' cannot be normalised (--no-normalize-2d keeps pixels)", what);
  const auto order = rank_persons(s, sc, out.M);
  const int T = std::min(s.frames, out.T);
  const std::size_t plane = static_cast<std::size_t>(out.T) * out.V * out.M;
  for (std::size_t slot = 0; slot < order.size(); ++slot) {
    const std::size_t m = static_cast<std::size_t>(order[slot]);
    for (int t = 0; t < T; ++t)
      for (int v = 0; v < s.joints; ++v) {
        const std::size_t src = (m * s.frames + t) * s.joints + v;
        const std::size_t at = (static_cast<std::size_t>(t) * out.V + v) * out.M + slot;
        for (int c = 0; c < s.coords; ++c) {
          float x = kp[src * s.coords + c];
          if (norm) {
            const double half = (c == 0 ? s.w : s.h) / 2;
            x = static_cast<float>((x - half) / half);
          }
          dst[c * plane + at] = x;
        }
        if (opt.score && s.has_score) dst[s.coords * plane + at] = sc[src];
      }
  }
  for (std::size_t k = 0; k < plane * out.C; ++k)
    NE_CHECK(std::isfinite(dst[k]), DataError, "{}: a keypoint or score is NaN or infinite", what);
}

// The selected annotations per split, and what they share (checked equal in every sample).
struct Picked {
  std::vector<std::pair<std::string, std::vector<Annotation>>> splits;
  std::int64_t max_label = 0;
  int max_frames = 0, joints = -1, coords = -1;
  bool score = false;
};

// First pass over the selected annotations: fields, shapes and labels checked, nothing copied; a
// bad one is skipped (into rep) with --skip-bad.
Picked read_annotations(const Root& root, const std::vector<std::pair<std::string, std::vector<std::size_t>>>& splits,
                        const PysklOptions& opt, const std::string& file, Report& rep) {
  Picked p;
  for (const auto& [split, idx] : splits) {
    std::vector<Annotation> anns;
    for (auto i : idx) {
      try {
        Annotation a = parse_annotation(*root.annotations->items[i], file, i);
        NE_CHECK(a.label >= 0, DataError, "{}: sample '{}': negative label {}", file, a.name, a.label);
        if (p.joints < 0) std::tie(p.joints, p.coords, p.score) = std::tuple(a.joints, a.coords, a.has_score);
        NE_CHECK(a.joints == p.joints && a.coords == p.coords && a.has_score == p.score, DataError,
                 "{}: sample '{}' has {} joints x {} coordinates{}, the first sample {} x {}{}", file, a.name,
                 a.joints, a.coords, a.has_score ? " with scores" : "", p.joints, p.coords,
                 p.score ? " with scores" : "");
        p.max_label = std::max(p.max_label, a.label);
        p.max_frames = std::max(p.max_frames, a.frames);
        anns.push_back(std::move(a));
      } catch (const DataError& e) {
        if (!opt.skip_bad) throw;
        NE_LOG_WARN("[prepare pyskl] skipping {}", e.what());
        rep.skipped.push_back(e.what());
      }
    }
    p.splits.emplace_back(split, std::move(anns));
  }
  return p;
}

DatasetMeta make_meta(const PysklOptions& opt, const Picked& p, const Shape& shape, const std::vector<std::string>& names,
                      const Report& rep) {
  DatasetMeta meta;
  meta.name = opt.ann.stem().string();
  meta.num_classes = static_cast<int>(names.size());
  meta.class_names = names;
  meta.channels = shape.C;
  meta.max_frames = shape.T;
  meta.persons = shape.M;
  meta.units = p.coords == 2 ? (opt.normalize_2d ? "image-normalised" : "pixels") : "m";
  meta.coords = p.coords;  // a 2-D score channel is not rotated by the augmentation
  meta.benchmark = opt.splits.empty() ? "all" : opt.splits[0];
  meta.layout = layout_for(p.joints, p.coords, opt);
  meta.provenance = {{"importer", "prepare pyskl"},
                     {"source", stdfs::absolute(opt.ann).string()},
                     {"splits", opt.splits},
                     {"channels", p.coords == 2 ? (shape.C == 3 ? "x, y, keypoint_score" : "x, y") : "x, y, z"},
                     {"persons", "top M by mean keypoint_score (file order without scores)"},
                     {"normalize_2d", p.coords == 2 && opt.normalize_2d},
                     {"skipped", rep.skipped}};
  return meta;
}

}  // namespace

Report import_pyskl(const PysklOptions& opt) {
  const std::string file = opt.ann.string();
  NE_CHECK(opt.persons >= 1 && opt.persons <= 64, ConfigError, "--persons must be in [1, 64]");
  NE_CHECK(opt.max_frames >= 0 && opt.max_frames <= DatasetMeta::kMaxFrames, ConfigError, "--max-frames out of range");
  MappedFile map(opt.ann);  // the arrays are read in place
  NE_LOG_INFO("[prepare pyskl] reading {} ({:.1f} MB)", file, map.view().size() / 1e6);
  pickle::Machine machine(map.view(), file, kFail);
  const Root root = parse_root(machine.run(), file);
  Report rep;
  const Picked p = read_annotations(root, pick_splits(root, opt, file), opt, file, rep);
  NE_CHECK(p.joints > 0, DataError, "{}: no annotation selected", file);
  const auto names = class_names(opt, p.max_label);
  for (const auto& [split, anns] : p.splits)
    for (const auto& a : anns)
      NE_CHECK(a.label < static_cast<std::int64_t>(names.size()), DataError,
               "{}: sample '{}': label {} is outside the class list (0..{})", file, a.name, a.label, names.size() - 1);

  const Shape shape{opt.max_frames > 0 ? opt.max_frames : p.max_frames, p.joints,
                    p.coords + (p.score && opt.score ? 1 : 0), opt.persons};
  DatasetMeta meta = make_meta(opt, p, shape, names, rep);
  StagedDir staged(opt.out);
  DatasetWriter w(staged.temp_path(), std::move(meta));
  std::vector<float> sample(static_cast<std::size_t>(shape.C) * shape.T * shape.V * shape.M);
  Report::Written written{opt.out, {}};
  int cut = 0;
  for (const auto& [split, anns] : p.splits) {
    w.begin_split(split, static_cast<std::int64_t>(anns.size()));
    for (const auto& a : anns) {
      std::fill(sample.begin(), sample.end(), 0.f);
      fill(a, shape, opt, file, sample.data());
      cut += a.frames > shape.T;
      w.add(sample.data(), a.label, a.name);
    }
    w.end_split();
    written.splits.emplace_back(split, static_cast<std::int64_t>(anns.size()));
    NE_LOG_INFO("[prepare pyskl] {}: {} samples", split, anns.size());
  }
  if (cut > 0) rep.warnings.push_back(fmt::format("{} samples longer than --max-frames {} were cut", cut, shape.T));
  if (p.coords == 3 && p.joints == 25)
    rep.warnings.push_back("3D NTU keypoints are stored as the file holds them (pyskl's PreNormalize3D is not applied)");
  w.finish();
  staged.commit();
  rep.datasets.push_back(written);
  return rep;
}

}  // namespace ne::data::import
