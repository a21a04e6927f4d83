#include "data/importers/generic.h"

#include <algorithm>
#include <fstream>
#include <map>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/import_common.h"

namespace ne::data::import {
namespace sfs = std::filesystem;

namespace {

struct Entry {
  std::string name, split;
  sfs::path file;
  int label = 0, subject = 0, view = 0, frames = 0;
};

// Reads a sequence file: one frame per line, `per_frame` numbers. Returns frames x per_frame.
std::vector<float> read_csv(const sfs::path& p, std::size_t per_frame) {
  std::ifstream in(p, std::ios::binary);
  NE_CHECK(in, DataError, "{}: cannot open", p.string());
  std::vector<float> out;
  std::string line;
  std::vector<std::string_view> tok;
  int ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    std::replace(line.begin(), line.end(), ',', ' ');
    split_ws(line, tok);
    if (tok.empty() || tok[0][0] == '#') continue;
    NE_CHECK(tok.size() == per_frame, DataError, "{}:{}: {} values, expected {} (persons x joints x channels)",
             p.string(), ln, tok.size(), per_frame);
    for (auto t : tok) {
      double v;
      NE_CHECK(parse_double(t, v), DataError, "{}:{}: bad number '{}'", p.string(), ln, std::string(t));
      out.push_back(static_cast<float>(v));
    }
  }
  NE_CHECK(!out.empty(), DataError, "{}: no frames", p.string());
  return out;
}

}  // namespace

Report import_generic(const GenericOptions& opt) {
  const std::string what = opt.manifest.string();
  auto j = json::read_file(opt.manifest);
  json::check_keys(j, {"name", "class_names", "num_classes", "channels", "persons", "max_frames", "units", "skeleton",
                       "split_by", "samples", "description", "benchmark"},
                   what);
  DatasetMeta meta;
  meta.name = json::get<std::string>(j, "name", what);
  meta.class_names = json::get_or<std::vector<std::string>>(j, "class_names", {}, what);
  meta.num_classes = json::get_or<int>(j, "num_classes", static_cast<int>(meta.class_names.size()), what);
  meta.channels = json::get_or<int>(j, "channels", 3, what);
  meta.persons = json::get_or<int>(j, "persons", 1, what);
  meta.units = json::get_or<std::string>(j, "units", "m", what);
  NE_CHECK(j.contains("skeleton"), DataError, "{}: missing key 'skeleton'", what);
  meta.layout = SkeletonLayout::from_json(j["skeleton"], what + ": skeleton");
  int max_frames = json::get_or<int>(j, "max_frames", 0, what);
  const std::size_t per_frame = static_cast<std::size_t>(meta.persons) * meta.joints() * meta.channels;

  // split_by: {"key": "subject" | "view", "<split>": [ids], ...}
  std::string split_key;
  std::map<int, std::string> split_of_id;
  if (j.contains("split_by")) {
    const auto& sb = j["split_by"];
    split_key = json::get<std::string>(sb, "key", what + ": split_by");
    NE_CHECK(split_key == "subject" || split_key == "view", DataError, "{}: split_by.key must be subject or view", what);
    for (auto it = sb.begin(); it != sb.end(); ++it)
      if (it.key() != "key")
        for (int id : it.value().get<std::vector<int>>()) split_of_id[id] = it.key();
  }
  NE_CHECK(j.contains("samples") && j["samples"].is_array() && !j["samples"].empty(), DataError,
           "{}: 'samples' must be a non-empty array", what);
  const sfs::path base = opt.manifest.parent_path();
  std::vector<Entry> entries;
  std::vector<std::string> split_order;
  for (std::size_t i = 0; i < j["samples"].size(); ++i) {
    const auto& s = j["samples"][i];
    const std::string w = fmt::format("{}: samples[{}]", what, i);
    json::check_keys(s, {"name", "file", "label", "subject", "view", "split"}, w);
    Entry e;
    e.file = base / json::get<std::string>(s, "file", w);
    e.name = json::get_or<std::string>(s, "name", e.file.stem().string(), w);
    e.label = json::get<int>(s, "label", w);
    NE_CHECK(e.label >= 0 && e.label < meta.num_classes, DataError, "{}: label {} not in 0..{}", w, e.label,
             meta.num_classes - 1);
    e.subject = json::get_or<int>(s, "subject", 0, w);
    e.view = json::get_or<int>(s, "view", 0, w);
    e.split = json::get_or<std::string>(s, "split", "", w);
    if (e.split.empty() && !split_key.empty()) {
      auto it = split_of_id.find(split_key == "subject" ? e.subject : e.view);
      if (it == split_of_id.end()) continue;  // in no split
      e.split = it->second;
    }
    NE_CHECK(!e.split.empty(), DataError, "{}: no 'split' and no split_by rule", w);
    if (std::find(split_order.begin(), split_order.end(), e.split) == split_order.end()) split_order.push_back(e.split);
    entries.push_back(e);
  }

  Report rep;
  // Pass 1: frame counts (and validation); sequences are read again when written.
  int longest = 0;
  std::vector<bool> ok(entries.size(), true);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    try {
      entries[i].frames = static_cast<int>(read_csv(entries[i].file, per_frame).size() / per_frame);
      longest = std::max(longest, entries[i].frames);
    } catch (const DataError& e) {
      if (!opt.skip_bad) throw;
      NE_LOG_WARN("[prepare generic] skipping {}", e.what());
      rep.skipped.push_back(e.what());
      ok[i] = false;
    }
  }
  if (max_frames == 0) max_frames = longest;
  meta.max_frames = max_frames;
  meta.benchmark = json::get_or<std::string>(j, "benchmark", "", what);
  meta.provenance = {{"importer", "prepare generic"}, {"manifest", sfs::absolute(opt.manifest).string()},
                     {"skipped", rep.skipped}};
  StagedDir staged(opt.out);  // written under a temp name, renamed into place at the end
  DatasetWriter w(staged.temp_path(), meta);
  Report::Written written{opt.out, {}};
  std::vector<float> sample(per_frame * static_cast<std::size_t>(max_frames));
  for (const auto& split : split_order) {
    w.begin_split(split);
    std::string tsv = "name\tlabel\tsubject\tview\tframes\n";
    std::int64_t n = 0;
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const auto& e = entries[i];
      if (e.split != split || !ok[i]) continue;
      NE_CHECK(e.frames <= max_frames, DataError, "{}: {} frames, more than max_frames {}", e.file.string(), e.frames,
               max_frames);
      auto frames = read_csv(e.file, per_frame);
      tmvc_to_ctvm(frames.data(), e.frames, max_frames, meta.joints(), meta.persons, meta.channels, sample.data());
      w.add(sample.data(), e.label, e.name);
      tsv += fmt::format("{}\t{}\t{}\t{}\t{}\n", e.name, e.label, e.subject, e.view, e.frames);
      ++n;
    }
    w.end_split();
    ne::fs::write_text_atomic(staged.temp_path() / (split + "_samples.tsv"), tsv);
    written.splits.emplace_back(split, n);
    NE_LOG_INFO("[prepare generic] {}: {} sequences", split, n);
  }
  w.finish();
  staged.commit();
  rep.datasets.push_back(written);
  return rep;
}

}  // namespace ne::data::import
