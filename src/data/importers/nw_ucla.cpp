#include "data/importers/nw_ucla.h"

#include <algorithm>
#include <cstdio>

#include <fmt/ranges.h>

#include "common/error.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/import_common.h"

namespace ne::data::import {
namespace stdfs = std::filesystem;  // not "fs": ne::fs exists, and unity batches share a scope

namespace {

constexpr int kUclaJoints = 20;

bool contains(const std::vector<int>& v, int x) { return std::find(v.begin(), v.end(), x) != v.end(); }

}  // namespace

UclaSequence read_ucla_sequence(const stdfs::path& file) {
  const std::string what = file.string();
  UclaSequence s;
  s.name = file.stem().string();
  NE_CHECK(parse_ucla_name(s.name, s.id), DataError, "{}: file name is not of the form aAA_sSS_eEE_vVV.json", what);
  auto j = json::read_file(file);
  auto fname = json::get<std::string>(j, "file_name", what);
  NE_CHECK(fname == s.name, DataError, "{}: file_name '{}' differs from the file's name", what, fname);
  int label = json::get<int>(j, "label", what);
  int want = ucla_class_of_action(s.id.action);
  NE_CHECK(want > 0, DataError, "{}: unknown NW-UCLA action a{:02d}", what, s.id.action);
  NE_CHECK(label == want, DataError, "{}: label {} but action a{:02d} is class {}", what, label, s.id.action, want);
  s.label = label - 1;
  NE_CHECK(j.contains("skeletons") && j["skeletons"].is_array(), DataError, "{}: missing 'skeletons' array", what);
  const auto& sk = j["skeletons"];
  NE_CHECK(!sk.empty(), DataError, "{}: 'skeletons' has no frames", what);
  NE_CHECK(sk.size() <= 100000, DataError, "{}: absurd frame count {}", what, sk.size());
  s.frames = static_cast<int>(sk.size());
  s.tvc.reserve(sk.size() * kUclaJoints * 3);
  for (std::size_t t = 0; t < sk.size(); ++t) {
    const auto& fr = sk[t];
    NE_CHECK(fr.is_array() && fr.size() == kUclaJoints, DataError, "{}: frame {} has {} joints, expected {}", what, t,
             fr.is_array() ? fr.size() : 0, kUclaJoints);
    for (std::size_t v = 0; v < kUclaJoints; ++v) {
      const auto& p = fr[v];
      NE_CHECK(p.is_array() && p.size() == 3, DataError, "{}: frame {} joint {} is not [x, y, z]", what, t, v + 1);
      for (int c = 0; c < 3; ++c) {
        NE_CHECK(p[c].is_number(), DataError, "{}: frame {} joint {} coordinate {} is not a number", what, t, v + 1,
                 c);
        s.tvc.push_back(static_cast<float>(p[c].get<double>()));
      }
    }
  }
  return s;
}

bool parse_ucla_name(const std::string& stem, UclaName& out) {
  int a, s, e, v;
  char tail;
  if (stem.size() != 15 || std::sscanf(stem.c_str(), "a%2d_s%2d_e%2d_v%2d%c", &a, &s, &e, &v, &tail) != 4)
    return false;
  out = {a, s, e, v};
  return true;
}

int ucla_class_of_action(int action) {
  static const int codes[10] = {1, 2, 3, 4, 5, 6, 8, 9, 11, 12};
  for (int k = 0; k < 10; ++k)
    if (codes[k] == action) return k + 1;
  return 0;
}

const std::vector<std::string>& ucla_class_names() {
  static const std::vector<std::string> names = {
      "pick up with one hand", "pick up with two hands", "drop trash", "walk around", "sit down",
      "stand up",              "donning",                "doffing",    "throw",       "carry"};
  return names;
}

Report import_nw_ucla(const UclaOptions& opt) {
  NE_CHECK(stdfs::is_directory(opt.raw), ConfigError, "--raw {}: not a folder", opt.raw.string());
  std::vector<stdfs::path> files;
  for (const auto& e : stdfs::directory_iterator(opt.raw))
    if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  NE_CHECK(!files.empty(), DataError, "{}: no .json files", opt.raw.string());
  NE_LOG_INFO("[prepare nw-ucla] reading {} files from {}", files.size(), opt.raw.string());

  Report rep;
  std::vector<UclaSequence> seqs;  // all of NW-UCLA is ~14 MB as float32
  int max_frames = 0;
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      seqs.push_back(read_ucla_sequence(files[i]));
      max_frames = std::max(max_frames, seqs.back().frames);
    } catch (const DataError& e) {
      if (!opt.skip_bad) throw;
      NE_LOG_WARN("[prepare nw-ucla] skipping {}", e.what());
      rep.skipped.push_back(e.what());
    }
    if ((i + 1) % 500 == 0) NE_LOG_INFO("[prepare nw-ucla] read {}/{}", i + 1, files.size());
  }

  DatasetMeta meta;
  meta.name = "nw-ucla";
  meta.num_classes = 10;
  meta.class_names = ucla_class_names();
  meta.channels = 3;
  meta.max_frames = max_frames;
  meta.persons = 1;
  meta.units = "m";
  meta.benchmark = "xview";
  meta.layout = ucla20_layout();
  meta.provenance = {{"importer", "prepare nw-ucla"},
                     {"source", stdfs::absolute(opt.raw).string()},
                     {"train_views", opt.train_views},
                     {"test_views", opt.test_views},
                     {"order", "sorted by sample name"},
                     {"values", "raw camera coordinates (no centring); CTR-GCN feeder transform applies at load"},
                     {"skipped", rep.skipped}};
  StagedDir staged(opt.out);  // written under a temp name, renamed into place at the end
  DatasetWriter w(staged.temp_path(), meta);
  std::vector<float> sample(static_cast<std::size_t>(3) * max_frames * kUclaJoints);
  Report::Written written{opt.out, {}};
  for (const auto& [split, views] : {std::pair{std::string("train"), opt.train_views}, {"test", opt.test_views}}) {
    w.begin_split(split);
    std::int64_t n = 0;
    for (const auto& s : seqs) {
      if (!contains(views, s.id.view)) continue;
      tmvc_to_ctvm(s.tvc.data(), s.frames, max_frames, kUclaJoints, 1, 3, sample.data());
      w.add(sample.data(), s.label, s.name);
      ++n;
    }
    w.end_split();
    written.splits.emplace_back(split, n);
    NE_LOG_INFO("[prepare nw-ucla] {}: {} sequences (views {})", split, n, fmt::join(views, "+"));
  }
  w.finish();
  staged.commit();
  rep.datasets.push_back(written);
  return rep;
}

}  // namespace ne::data::import
