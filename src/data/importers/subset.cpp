#include "data/importers/subset.h"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <vector>

#include "common/error.h"
#include "common/log.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "data/dataset.h"

namespace ne::data::import {

std::vector<std::int64_t> draw_per_class(const std::vector<std::int64_t>& labels, int num_classes, int per_class,
                                         std::uint64_t seed, const std::vector<std::string>& class_names) {
  NE_CHECK(per_class >= 1, ConfigError, "--per-class must be >= 1, got {}", per_class);
  std::vector<std::vector<std::int64_t>> by_class(num_classes);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    NE_CHECK(labels[i] >= 0 && labels[i] < num_classes, DataError, "row {}: label {} not in 0..{}", i, labels[i],
             num_classes - 1);
    by_class[labels[i]].push_back(static_cast<std::int64_t>(i));
  }
  Rng rng(derive_seed(seed, seed_stream::kSubset));
  std::vector<std::int64_t> rows;
  for (int c = 0; c < num_classes; ++c) {
    auto& v = by_class[c];
    const std::string name = c < static_cast<int>(class_names.size()) ? " (" + class_names[c] + ")" : "";
    NE_CHECK(static_cast<int>(v.size()) >= per_class, DataError, "class {}{} has {} samples, fewer than --per-class {}",
             c, name, v.size(), per_class);
    rng.shuffle(v);  // every class draws from the one stream in class order: the same seed, the same subset
    rows.insert(rows.end(), v.begin(), v.begin() + per_class);
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

std::vector<std::int64_t> rows_from_names_file(const std::filesystem::path& file,
                                               const std::vector<std::string>& split_names) {
  std::ifstream in(file);
  NE_CHECK(in, DataError, "{}: cannot open the names file", file.string());
  std::map<std::string, std::int64_t> row_of;
  for (std::size_t i = 0; i < split_names.size(); ++i) row_of.emplace(split_names[i], static_cast<std::int64_t>(i));
  std::map<std::int64_t, int> seen;  // row -> line
  std::string line;
  for (int ln = 1; std::getline(in, line); ++ln) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    const auto b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#') continue;
    const auto name = line.substr(b);
    const auto it = row_of.find(name);
    NE_CHECK(it != row_of.end(), DataError, "{}:{}: sample '{}' is not in the split", file.string(), ln, name);
    const auto [prev, fresh] = seen.emplace(it->second, ln);
    NE_CHECK(fresh, DataError, "{}:{}: sample '{}' listed twice (first on line {})", file.string(), ln, name,
             prev->second);
  }
  NE_CHECK(!in.bad(), DataError, "{}: read error", file.string());
  NE_CHECK(!seen.empty(), DataError, "{}: lists no sample names", file.string());
  std::vector<std::int64_t> rows;
  for (const auto& [row, ln] : seen) rows.push_back(row);
  return rows;
}

namespace {

void copy_rows(DatasetWriter& w, const Split& s, const std::vector<std::int64_t>& rows) {
  const auto& names = s.names();
  std::vector<float> buf(static_cast<std::size_t>(s.sample_floats()));
  w.begin_split(s.name(), static_cast<std::int64_t>(rows.size()));
  for (const auto i : rows) {
    s.copy_sample(i, buf.data());
    s.release(i);  // streamed: the parent's pages are dropped as they are copied
    w.add(buf.data(), s.labels()[i], names.empty() ? std::string() : names[i]);
  }
  w.end_split();
}

}  // namespace

Report make_subset(const SubsetOptions& opt) {
  NE_CHECK((opt.per_class > 0) != !opt.names.empty(), ConfigError, "prepare subset: give --per-class N or --names FILE");
  NE_CHECK(std::filesystem::weakly_canonical(opt.from) != std::filesystem::weakly_canonical(opt.out), ConfigError,
           "prepare subset: --out {} is the parent dataset itself", opt.out.string());
  const Dataset parent(opt.from);
  const auto& meta = parent.meta();
  NE_CHECK(meta.has_split(opt.split), DataError, "{}: no split '{}'", opt.from.string(), opt.split);
  const auto& s = parent.split(opt.split);
  std::vector<std::int64_t> rows;
  if (opt.per_class > 0) {
    rows = draw_per_class(s.labels(), meta.num_classes, opt.per_class, opt.seed, meta.class_names);
  } else {
    NE_CHECK(!s.names().empty(), DataError, "{}: split '{}' has no sample names ({}_names.txt): --names cannot pick "
             "from it", opt.from.string(), opt.split, opt.split);
    rows = rows_from_names_file(opt.names, s.names());
  }
  DatasetMeta m = meta;
  m.provenance = {{"importer", "prepare subset"},
                  {"parent", std::filesystem::absolute(opt.from).string()},
                  {"parent_provenance", meta.provenance},
                  {"split", opt.split},
                  {"rows", rows.size()}};
  if (opt.per_class > 0) m.provenance["per_class"] = opt.per_class, m.provenance["seed"] = opt.seed;
  else m.provenance["names_file"] = std::filesystem::absolute(opt.names).string();
  StagedDir staged(opt.out);
  DatasetWriter w(staged.temp_path(), m);
  Report rep;
  Report::Written written{opt.out, {}};
  for (const auto& sm : meta.splits) {
    const auto& sp = parent.split(sm.name);
    std::vector<std::int64_t> all;
    if (sm.name == opt.split) {
      all = rows;
    } else {
      all.resize(static_cast<std::size_t>(sp.size()));
      for (std::int64_t i = 0; i < sp.size(); ++i) all[i] = i;
    }
    NE_LOG_INFO("[prepare subset] {}: {} of {} samples", sm.name, all.size(), sp.size());
    copy_rows(w, sp, all);
    written.splits.emplace_back(sm.name, static_cast<std::int64_t>(all.size()));
  }
  w.finish();
  staged.commit();
  rep.datasets.push_back(written);
  return rep;
}

}  // namespace ne::data::import
