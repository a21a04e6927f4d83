#include "data/importers/ntu_stats.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <set>

#include <fmt/format.h>

#include "common/error.h"
#include "data/importers/import_common.h"

namespace ne::data::import {
namespace stdfs = std::filesystem;  // not "fs": ne::fs exists, and unity batches share a scope

namespace {

// Whitespace-separated tokens of a text file with the line of each (CRLF or LF, final newline optional).
std::vector<std::pair<std::string, int>> read_tokens(const stdfs::path& p) {
  std::ifstream in(p, std::ios::binary);
  NE_CHECK(in, DataError, "{}: cannot open (the statistics folder needs it)", p.string());
  std::vector<std::pair<std::string, int>> out;
  std::string line;
  std::vector<std::string_view> tok;
  int ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    split_ws(line, tok);
    for (auto t : tok) out.emplace_back(std::string(t), ln);
  }
  return out;
}

std::vector<int> read_ints(const stdfs::path& p, std::size_t n, int lo, int hi) {
  auto toks = read_tokens(p);
  NE_CHECK(toks.size() == n, DataError, "{}: {} values but skes_available_name.txt has {} names", p.string(),
           toks.size(), n);
  std::vector<int> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::int64_t x;
    NE_CHECK(parse_int64(toks[i].first, x) && x >= lo && x <= hi, DataError, "{}:{}: '{}' is not an integer in {}..{}",
             p.string(), toks[i].second, toks[i].first, lo, hi);
    v[i] = static_cast<int>(x);
  }
  return v;
}

}  // namespace

bool parse_ntu_name(const std::string& name, NtuName& o) {
  char tail;
  return name.size() == 20 && std::sscanf(name.c_str(), "S%3dC%3dP%3dR%3dA%3d%c", &o.setup, &o.camera, &o.performer,
                                          &o.replication, &o.action, &tail) == 5;
}

NtuStats load_ntu_stats(const stdfs::path& dir) {
  NE_CHECK(stdfs::is_directory(dir), ConfigError, "--stats {}: not a folder", dir.string());
  auto names = read_tokens(dir / "skes_available_name.txt");
  NE_CHECK(!names.empty(), DataError, "{}: no sample names", (dir / "skes_available_name.txt").string());
  const std::size_t n = names.size();
  NtuStats st;
  std::vector<NtuName> ids(n);
  for (std::size_t i = 0; i < n; ++i) {
    NE_CHECK(parse_ntu_name(names[i].first, ids[i]), DataError, "{}:{}: '{}' is not an NTU name SsssCcccPpppRrrrAaaa",
             (dir / "skes_available_name.txt").string(), names[i].second, names[i].first);
    st.ntu120 = st.ntu120 || ids[i].setup > 17 || ids[i].action > 60;
  }
  const int max_label = st.ntu120 ? 120 : 60;
  auto label = read_ints(dir / "label.txt", n, 1, max_label);
  auto performer = read_ints(dir / "performer.txt", n, 1, 106);
  auto camera = read_ints(dir / "camera.txt", n, 1, 3);
  auto setup = read_ints(dir / "setup.txt", n, 1, 32);
  auto repl = read_ints(dir / "replication.txt", n, 1, 2);
  std::set<std::string> missing;
  auto missing_file = dir / (st.ntu120 ? "NTU_RGBD120_samples_with_missing_skeletons.txt" : "samples_with_missing_skeletons.txt");
  if (stdfs::exists(missing_file))
    for (auto& [t, ln] : read_tokens(missing_file)) missing.insert(t);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& id = ids[i];
    const int line = static_cast<int>(i + 1);
    auto check = [&](int stat, int from_name, const char* file) {
      NE_CHECK(stat == from_name, DataError, "{}:{}: {} but the sample name {} says {}", (dir / file).string(), line,
               stat, names[i].first, from_name);
    };
    check(label[i], id.action, "label.txt");
    check(performer[i], id.performer, "performer.txt");
    check(camera[i], id.camera, "camera.txt");
    check(setup[i], id.setup, "setup.txt");
    check(repl[i], id.replication, "replication.txt");
    if (missing.count(names[i].first)) {
      st.excluded.push_back(names[i].first);
      continue;
    }
    st.entries.push_back({names[i].first, id, label[i] - 1});
  }
  return st;
}

std::vector<std::string> ntu_benchmarks(bool ntu120) {
  return ntu120 ? std::vector<std::string>{"xsub", "xset"} : std::vector<std::string>{"xsub", "xview"};
}

const std::vector<int>& ntu_xsub_train_subjects(bool ntu120) {
  static const std::vector<int> s60 = {1, 2, 4, 5, 8, 9, 13, 14, 15, 16, 17, 18, 19, 25, 27, 28, 31, 34, 35, 38};
  static const std::vector<int> s120 = {1,  2,  4,  5,  8,  9,  13, 14, 15, 16, 17, 18, 19, 25, 27, 28, 31, 34,
                                        35, 38, 45, 46, 47, 49, 50, 52, 53, 54, 55, 56, 57, 58, 59, 70, 74, 78,
                                        80, 81, 82, 83, 84, 85, 86, 89, 91, 92, 93, 94, 95, 97, 98, 100, 103};
  return ntu120 ? s120 : s60;
}

NtuSplit ntu_split(const std::vector<NtuEntry>& entries, const std::string& benchmark, bool ntu120) {
  auto group = [&](const std::vector<int>& ids, auto key) {
    std::vector<int> out;
    for (int id : ids)
      for (std::size_t i = 0; i < entries.size(); ++i)
        if (key(entries[i].id) == id) out.push_back(static_cast<int>(i));
    return out;
  };
  NtuSplit s;
  if (benchmark == "xsub") {
    const auto& train = ntu_xsub_train_subjects(ntu120);
    std::vector<int> test;
    for (int p = 1; p <= (ntu120 ? 106 : 40); ++p)
      if (std::find(train.begin(), train.end(), p) == train.end()) test.push_back(p);
    auto key = [](const NtuName& n) { return n.performer; };
    s.train = group(train, key);
    s.test = group(test, key);
  } else if (benchmark == "xview" && !ntu120) {
    auto key = [](const NtuName& n) { return n.camera; };
    s.train = group({2, 3}, key);
    s.test = group({1}, key);
  } else if (benchmark == "xset" && ntu120) {
    std::vector<int> even, odd;
    for (int k = 1; k <= 32; ++k) (k % 2 ? odd : even).push_back(k);
    auto key = [](const NtuName& n) { return n.setup; };
    s.train = group(even, key);
    s.test = group(odd, key);
  } else {
    throw ConfigError(fmt::format("benchmark '{}' is not one of NTU-{}'s ({})", benchmark, ntu120 ? 120 : 60,
                                  join(ntu_benchmarks(ntu120))));
  }
  return s;
}

}  // namespace ne::data::import
