#include "data/importers/generic.h"

#include <algorithm>
#include <deque>
#include <fstream>
#include <map>
#include <numeric>
#include <set>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/generic_skeleton.h"
#include "data/importers/import_common.h"

namespace ne::data::import {
namespace sfs = std::filesystem;
using Json = nlohmann::json;

namespace {

struct Entry {
  std::string name, split;
  sfs::path file;
  std::size_t index = 0;  // samples[index] in the manifest
  int label = 0, subject = 0, view = 0;
  int frames = 0;           // frame lines in the file: the true length
  int zero_frames = 0;      // all-zero frames among them (kept: a tracking dropout is still a frame)
  int persons_present = 0;  // persons with a non-zero value in some frame
  bool ok = true;           // false: skipped under --skip-bad
};

// Reads a sequence file: one frame per line, `per_frame` numbers. Returns frames x per_frame.
std::vector<float> read_csv(const sfs::path& p, std::size_t per_frame) {
  std::error_code ec;
  NE_CHECK(!sfs::exists(p, ec) || sfs::is_regular_file(p, ec), DataError, "{}: not a regular file", p.string());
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

// ---- the import plan: manifest, splits, pass 1 over the sequence files ---------------------------

int split_rank(const std::string& s) { return s == "train" ? 0 : s == "test" ? 2 : 1; }

struct Plan {
  DatasetMeta meta;
  Graph graph;
  std::vector<Entry> entries;       // the samples in some split, sorted by name
  std::vector<std::string> splits;  // train, the others by name, test
  std::string split_key;
  bool max_frames_given = false;
  std::size_t per_frame = 0;
  Report rep;  // unmatched, skipped, warnings
};

// The manifest's header keys into p.meta / p.graph; returns max_frames as given (0: the longest).
int read_header(const Json& j, const std::string& what, Plan& p) {
  DatasetMeta& meta = p.meta;
  meta.name = json::get<std::string>(j, "name", what);
  meta.class_names = json::get_or<std::vector<std::string>>(j, "class_names", {}, what);
  meta.num_classes = json::get_or<int>(j, "num_classes", static_cast<int>(meta.class_names.size()), what);
  meta.channels = json::get_or<int>(j, "channels", 3, what);
  meta.persons = json::get_or<int>(j, "persons", 1, what);
  meta.units = json::get_or<std::string>(j, "units", "m", what);
  meta.benchmark = json::get_or<std::string>(j, "benchmark", "", what);
  NE_CHECK(j.contains("skeleton"), DataError, "{}: missing key 'skeleton'", what);
  p.graph = parse_skeleton(j["skeleton"], what);
  meta.layout = p.graph.layout;
  int max_frames = json::get_or<int>(j, "max_frames", 0, what);
  NE_CHECK(max_frames >= 0, DataError, "{}: max_frames must be >= 0, got {}", what, max_frames);
  p.max_frames_given = max_frames > 0;
  NE_CHECK(meta.channels >= 1 && meta.channels <= 16, DataError, "{}: channels must be 1..16, got {}", what,
           meta.channels);
  NE_CHECK(meta.persons >= 1 && meta.persons <= 8, DataError, "{}: persons must be 1..8, got {}", what, meta.persons);
  p.per_frame = static_cast<std::size_t>(meta.persons) * meta.joints() * meta.channels;
  return max_frames;
}

// split_by: {"key": "subject" | "view", "<split>": [ids], ...} -> id -> split (empty without it).
std::map<int, std::string> read_split_by(const Json& j, const std::string& what, Plan& p) {
  std::map<int, std::string> split_of_id;
  if (!j.contains("split_by")) return split_of_id;
  const auto& sb = j["split_by"];
  const std::string w = what + ": split_by";
  p.split_key = json::get<std::string>(sb, "key", w);
  NE_CHECK(p.split_key == "subject" || p.split_key == "view", DataError, "{}: key must be subject or view, got '{}'",
           w, p.split_key);
  for (auto it = sb.begin(); it != sb.end(); ++it) {
    if (it.key() == "key") continue;
    NE_CHECK(!it.key().empty(), DataError, "{}: empty split name", w);
    const auto ids = json::get<std::vector<int>>(sb, it.key().c_str(), w);
    for (int id : ids) {
      auto [at, fresh] = split_of_id.emplace(id, it.key());
      NE_CHECK(fresh || at->second == it.key(), DataError, "{}: {} {} is listed in two splits, '{}' and '{}'", w,
               p.split_key, id, at->second, it.key());
    }
  }
  p.rep.split_rule = true;
  return split_of_id;
}

// samples[i] as an Entry (its split still empty when split_by decides it).
Entry read_sample(const Json& s, std::size_t i, const sfs::path& base, const std::string& w, const Plan& p,
                  std::map<std::string, std::size_t>& index_of_name) {
  NE_CHECK(s.is_object(), DataError, "{}: must be an object", w);
  json::check_keys(s, {"name", "file", "label", "subject", "view", "split"}, w);
  Entry e;
  e.index = i;
  e.file = base / json::get<std::string>(s, "file", w);
  e.name = json::get_or<std::string>(s, "name", e.file.stem().string(), w);
  NE_CHECK(!e.name.empty() && e.name.find_first_of("\n\r\t") == std::string::npos, DataError,
           "{}: the sample name must be non-empty, without tabs or line breaks", w);
  auto [prev, fresh] = index_of_name.emplace(e.name, i);
  NE_CHECK(fresh, DataError, "{}: sample name '{}' is already used by samples[{}] (names must be unique)", w, e.name,
           prev->second);
  e.label = json::get<int>(s, "label", w);
  NE_CHECK(e.label >= 0 && e.label < p.meta.num_classes, DataError, "{}: label {} not in 0..{}", w, e.label,
           p.meta.num_classes - 1);
  e.subject = json::get_or<int>(s, "subject", 0, w);
  e.view = json::get_or<int>(s, "view", 0, w);
  e.split = json::get_or<std::string>(s, "split", "", w);
  return e;
}

// With --strict, samples that match no split of split_by are an error naming the rule and them.
void refuse_unmatched(const GenericOptions& opt, const std::string& what, const Plan& p,
                      const std::map<int, std::string>& split_of_id) {
  if (!opt.strict || p.rep.unmatched.empty()) return;
  std::vector<std::string> ids;
  for (const auto& [id, split] : split_of_id) ids.push_back(fmt::format("{}: {}", id, split));
  const std::size_t shown = std::min<std::size_t>(p.rep.unmatched.size(), 10);
  throw DataError(fmt::format(
      "{}: {} sample(s) match no split of split_by (key {}; {}): {}{} (--strict; without it they are left out and "
      "reported)",
      what, p.rep.unmatched.size(), p.split_key, join(ids),
      join({p.rep.unmatched.begin(), p.rep.unmatched.begin() + static_cast<std::ptrdiff_t>(shown)}),
      shown < p.rep.unmatched.size() ? ", ..." : ""));
}

// The samples in some split into p.entries, sorted by name, and p.splits in their fixed order (the
// output does not depend on the manifest's order); the others into p.rep.unmatched.
void read_samples(const Json& j, const GenericOptions& opt, const std::string& what, Plan& p) {
  const auto split_of_id = read_split_by(j, what, p);
  NE_CHECK(j.contains("samples") && j["samples"].is_array() && !j["samples"].empty(), DataError,
           "{}: 'samples' must be a non-empty array", what);
  const sfs::path base = opt.manifest.parent_path();
  std::map<std::string, std::size_t> index_of_name;
  std::vector<std::pair<std::string, std::string>> unmatched;  // (name, "name (subject 7)")
  std::set<std::string> split_names;
  for (std::size_t i = 0; i < j["samples"].size(); ++i) {
    const std::string w = fmt::format("{}: samples[{}]", what, i);
    Entry e = read_sample(j["samples"][i], i, base, w, p, index_of_name);
    if (e.split.empty() && !p.split_key.empty()) {
      const int id = p.split_key == "subject" ? e.subject : e.view;
      auto it = split_of_id.find(id);
      if (it == split_of_id.end()) {  // in no split: counted and reported (an error with --strict)
        unmatched.emplace_back(e.name, fmt::format("{} ({} {})", e.name, p.split_key, id));
        continue;
      }
      e.split = it->second;
    }
    NE_CHECK(!e.split.empty(), DataError, "{}: no 'split' and no split_by rule", w);
    split_names.insert(e.split);
    p.entries.push_back(e);
  }
  std::sort(unmatched.begin(), unmatched.end());
  for (auto& u : unmatched) p.rep.unmatched.push_back(u.second);
  refuse_unmatched(opt, what, p, split_of_id);
  NE_CHECK(!p.entries.empty(), DataError, "{}: no sample is in a split ({} match no split of split_by)", what,
           unmatched.size());
  std::sort(p.entries.begin(), p.entries.end(), [](const Entry& a, const Entry& b) { return a.name < b.name; });
  p.splits.assign(split_names.begin(), split_names.end());
  std::stable_sort(p.splits.begin(), p.splits.end(),
                   [](const std::string& a, const std::string& b) { return split_rank(a) < split_rank(b); });
}

// Pass 1: each file's frame count, all-zero frames and persons present (and validation; sequences
// are read again when written). A bad file is skipped with --skip-bad. Returns the longest.
int count_frames(const GenericOptions& opt, Plan& p) {
  int longest = 0;
  const int V = p.meta.joints(), M = p.meta.persons, Cc = p.meta.channels;
  for (auto& e : p.entries) {
    try {
      const auto x = read_csv(e.file, p.per_frame);
      e.frames = static_cast<int>(x.size() / p.per_frame);
      std::vector<bool> present(M, false);
      for (int t = 0; t < e.frames; ++t) {
        bool any = false;
        for (int m = 0; m < M; ++m)
          for (std::size_t k = 0; k < static_cast<std::size_t>(V) * Cc; ++k)
            if (x[(static_cast<std::size_t>(t) * M + m) * V * Cc + k] != 0.f) present[m] = any = true;
        e.zero_frames += !any;
      }
      e.persons_present = static_cast<int>(std::count(present.begin(), present.end(), true));
      longest = std::max(longest, e.frames);
    } catch (const DataError& err) {
      if (!opt.skip_bad) throw;
      NE_LOG_WARN("[prepare generic] skipping {}", err.what());
      p.rep.skipped.push_back(err.what());
      e.ok = false;
    }
  }
  return longest;
}

// What training will make of an unusual skeleton: 2-D or other channel counts, joints without a bone.
void add_warnings(Plan& p) {
  const DatasetMeta& meta = p.meta;
  if (meta.channels == 2)
    p.rep.warnings.push_back(
        "2-D skeleton (channels 2): training must use data.feeder \"ntu\" (the \"ucla\" feeder needs x, y, z and is "
        "refused); data.random_rot rotates in the x-y plane; the CM-MoE gate takes 3 x 2 channels");
  else if (meta.channels != 3)
    p.rep.warnings.push_back(fmt::format(
        "channels {}: data.feeder \"ucla\" needs 3 channels and is refused at training; data.random_rot is skipped "
        "(it rotates 2 or 3 coordinate channels); the CM-MoE gate takes 3 x {} channels",
        meta.channels, meta.channels));
  if (!p.graph.isolated.empty() && meta.joints() > 1) {
    std::vector<std::string> s;
    for (int v : p.graph.isolated) s.push_back(std::to_string(v + p.graph.base));
    p.rep.warnings.push_back(fmt::format("joints {} have no edge: their bone is zero", join(s)));
  }
}

Plan make_plan(const GenericOptions& opt) {
  const std::string what = opt.manifest.string();
  auto j = json::read_file(opt.manifest);
  NE_CHECK(j.is_object(), DataError, "{}: the manifest must be a JSON object", what);
  json::check_keys(j, {"name", "class_names", "num_classes", "channels", "persons", "max_frames", "units", "skeleton",
                       "split_by", "samples", "description", "benchmark"},
                   what);
  Plan p;
  int max_frames = read_header(j, what, p);
  read_samples(j, opt, what, p);
  const int longest = count_frames(opt, p);
  NE_CHECK(longest > 0, DataError, "{}: every sequence file was skipped", what);
  if (max_frames == 0) max_frames = longest;
  for (const auto& e : p.entries)
    NE_CHECK(!e.ok || e.frames <= max_frames, DataError, "{}: {} frames, more than max_frames {}", e.file.string(),
             e.frames, max_frames);
  p.meta.max_frames = max_frames;
  {
    DatasetMeta check = p.meta;  // what meta.json will be checked against, before any allocation
    check.splits = {{p.splits.front(), 0}};
    check.validate(what);
  }
  add_warnings(p);
  return p;
}

}  // namespace

Report import_generic(const GenericOptions& opt) {
  Plan p = make_plan(opt);
  const auto& meta = p.meta;
  Report rep = p.rep;
  p.meta.provenance = {{"importer", "prepare generic"},
                       {"manifest", sfs::absolute(opt.manifest).string()},
                       {"skipped", rep.skipped},
                       {"unmatched_split", {{"count", rep.unmatched.size()}, {"samples", rep.unmatched}}},
                       {"edges", p.graph.undirected ? "undirected 'edges', oriented breadth-first from the centre"
                                                    : "directed 'inward_edges' as given"},
                       {"frames", "each sequence's number of frame lines"}};
  StagedDir staged(opt.out);  // written under a temp name, renamed into place at the end
  DatasetWriter w(staged.temp_path(), meta);
  Report::Written written{opt.out, {}};
  const int T = meta.max_frames;
  std::vector<float> sample(p.per_frame * static_cast<std::size_t>(T));
  for (const auto& split : p.splits) {
    w.begin_split(split);
    std::string tsv = "name\tlabel\tsubject\tview\tframes\n";
    std::vector<std::int32_t> frames;
    for (const auto& e : p.entries) {
      if (e.split != split || !e.ok) continue;
      auto x = read_csv(e.file, p.per_frame);
      NE_CHECK(x.size() == p.per_frame * static_cast<std::size_t>(e.frames), DataError,
               "{}: changed while it was imported", e.file.string());
      tmvc_to_ctvm(x.data(), e.frames, T, meta.joints(), meta.persons, meta.channels, sample.data());
      w.add(sample.data(), e.label, e.name);
      frames.push_back(e.frames);
      tsv += fmt::format("{}\t{}\t{}\t{}\t{}\n", e.name, e.label, e.subject, e.view, e.frames);
    }
    w.end_split();
    // The writer counts non-zero frames (the CTR-GCN rule), which would cut a sequence at an
    // all-zero frame in its middle (a tracking dropout); the generic format knows each length.
    npy::save(split_frames_path(staged.temp_path(), split), frames);
    ne::fs::write_text_atomic(staged.temp_path() / (split + "_samples.tsv"), tsv);
    written.splits.emplace_back(split, static_cast<std::int64_t>(frames.size()));
    NE_LOG_INFO("[prepare generic] {}: {} sequences", split, frames.size());
  }
  w.finish();
  staged.commit();
  rep.datasets.push_back(written);
  return rep;
}

std::string dry_run_generic(const GenericOptions& opt) {
  Plan p = make_plan(opt);
  const auto& m = p.meta;
  const auto& g = p.graph;
  std::string s = fmt::format("dry run: nothing written{}\n",
                              opt.out.empty() ? std::string() : " (would write " + opt.out.string() + ")");
  s += fmt::format("dataset {}: {} classes, channels {}, persons {}, joints {}, max_frames {}{}\n", m.name,
                   m.num_classes, m.channels, m.persons, m.joints(), m.max_frames,
                   p.max_frames_given ? "" : " (the longest sequence)");
  s += fmt::format("skeleton {}: centre {}, {} edges {} (child->parent, index_base {}): {}\n", g.layout.name,
                   g.layout.center + g.base, g.layout.inward.size(),
                   g.undirected ? "oriented breadth-first from the centre" : "as given", g.base, edges_str(g));
  for (const auto& split : p.splits) {
    std::vector<int> fr;
    std::vector<std::int64_t> per_class(m.num_classes, 0), persons(m.persons + 1, 0);
    int with_zero = 0;
    for (const auto& e : p.entries) {
      if (e.split != split || !e.ok) continue;
      fr.push_back(e.frames);
      ++per_class[e.label];
      ++persons[e.persons_present];
      with_zero += e.zero_frames > 0;
    }
    std::sort(fr.begin(), fr.end());
    s += fmt::format("split {}: {} samples", split, fr.size());
    if (!fr.empty()) {
      const std::size_t n = fr.size();
      const double med = n % 2 ? fr[n / 2] : 0.5 * (fr[n / 2 - 1] + fr[n / 2]);
      s += fmt::format("; frames min {} / median {:g} / max {}", fr.front(), med, fr.back());
    }
    std::vector<std::string> pc;
    for (int k = 0; k < m.num_classes; ++k)
      pc.push_back(fmt::format("{} {}", k < static_cast<int>(m.class_names.size()) ? m.class_names[k]
                                                                                    : fmt::format("class {}", k),
                               per_class[k]));
    s += "\n  per class: " + join(pc) + "\n";
    std::vector<std::string> pp;
    for (int k = 0; k <= m.persons; ++k)
      if (persons[k]) pp.push_back(fmt::format("{} person{}: {}", k, k == 1 ? "" : "s", persons[k]));
    s += "  persons present: " + (pp.empty() ? std::string("-") : join(pp)) + "\n";
    if (with_zero)
      s += fmt::format("  {} sequence(s) with all-zero frames (kept: the length is the number of frame lines)\n",
                       with_zero);
  }
  s += p.rep.summary();  // samples in no split, skipped files, warnings (no dataset written)
  return s;
}

}  // namespace ne::data::import
