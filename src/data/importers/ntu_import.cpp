#include "data/importers/ntu_import.h"

#include <map>
#include <memory>
#include <set>

#include "common/error.h"
#include "common/fs.h"
#include "common/log.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/ntu_denoise.h"
#include "data/importers/ntu_stats.h"

namespace ne::data::import {
namespace stdfs = std::filesystem;  // not "fs": ne::fs exists, and unity batches share a scope

namespace {

NtuPad pad_mode(const std::string& s, bool ntu120) {
  if (s == "zeros") return NtuPad::zeros;
  if (s == "copy") return NtuPad::copy;
  NE_CHECK(s == "auto", ConfigError, "--pad must be auto, zeros or copy, got '{}'", s);
  // The NTU-60 script pads a missing second actor with zeros, the NTU-120 script copies actor 1.
  return ntu120 ? NtuPad::copy : NtuPad::zeros;
}

DatasetMeta ntu_meta(const NtuOptions& opt, const NtuStats& st, const std::string& benchmark, NtuPad pad) {
  DatasetMeta meta;
  meta.name = st.ntu120 ? "ntu120" : "ntu60";
  meta.num_classes = st.num_classes();
  meta.channels = 3;
  meta.max_frames = opt.max_frames;
  meta.persons = 2;
  meta.units = "m";
  meta.benchmark = benchmark;
  meta.layout = ntu25_layout();
  meta.provenance = {{"importer", "prepare ntu"},
                     {"raw", stdfs::absolute(opt.raw).string()},
                     {"stats", stdfs::absolute(opt.stats).string()},
                     {"pipeline", "CTR-GCN data/ntu(120) get_raw_skes_data + get_raw_denoised_data + seq_transformation"},
                     {"second_actor_padding", pad == NtuPad::zeros ? "zeros" : "copy of actor 1"},
                     {"order", "official: grouped by training subject / camera / setup ID, file order within"}};
  return meta;
}

// What writing every benchmark's splits shares: the sequences found, the padding, one sample
// buffer, and the files found bad (so that later benchmarks skip them without reading them again).
struct NtuWriter {
  const NtuOptions& opt;
  const std::vector<NtuEntry>& present;
  NtuPad pad;
  std::vector<float> sample;
  std::map<std::string, std::string> bad;  // name -> reason
  Report& rep;

  // The split's sequences (indices into present) into w; returns how many were written.
  std::int64_t write_split(DatasetWriter& w, const std::string& benchmark, const std::string& split,
                           const std::vector<int>& idx) {
    w.begin_split(split);
    std::int64_t n = 0, done = 0;
    for (int i : idx) {
      const auto& e = present[i];
      ++done;
      if (bad.count(e.name)) continue;
      stdfs::path file = opt.raw / (e.name + ".skeleton");
      try {
        auto seq = read_ntu_skeleton(file);
        auto actors = ntu_denoise(seq, file.string());
        ntu_center(actors, file.string());
        ntu_to_sample(actors, opt.max_frames, pad, sample.data(), file.string());
      } catch (const DataError& err) {
        if (!opt.skip_bad) throw;
        NE_LOG_WARN("[prepare ntu] skipping {}", err.what());
        bad[e.name] = err.what();
        rep.skipped.push_back(err.what());
        continue;
      }
      w.add(sample.data(), e.label, e.name);
      ++n;
      if (done % 1000 == 0) NE_LOG_INFO("[prepare ntu] {} {}: {}/{} sequences", benchmark, split, done, idx.size());
    }
    w.end_split();
    NE_LOG_INFO("[prepare ntu] {} {}: {} sequences written", benchmark, split, n);
    return n;
  }
};

}  // namespace

Report import_ntu(const NtuOptions& opt) {
  NE_CHECK(stdfs::is_directory(opt.raw), ConfigError, "--raw {}: not a folder", opt.raw.string());
  NE_CHECK(opt.max_frames >= 1 && opt.max_frames <= 100000, ConfigError, "--max-frames must be in 1..100000");
  NtuStats st = load_ntu_stats(opt.stats);
  const std::string ds_name = st.ntu120 ? "ntu120" : "ntu60";
  auto benchmarks = opt.benchmarks.empty() ? ntu_benchmarks(st.ntu120) : opt.benchmarks;
  const NtuPad pad = pad_mode(opt.pad, st.ntu120);

  // The listed names present in SKELETON_DIR (a subset of NTU is fine).
  std::vector<NtuEntry> present;
  for (const auto& e : st.entries)
    if (stdfs::exists(opt.raw / (e.name + ".skeleton"))) present.push_back(e);
  NE_LOG_INFO("[prepare ntu] {}: {} names in the statistics ({} excluded by the missing-skeleton list), {} found in {}",
              ds_name, st.entries.size() + st.excluded.size(), st.excluded.size(), present.size(), opt.raw.string());
  NE_CHECK(!present.empty(), DataError, "{}: none of the {} names of {} has a .skeleton file here", opt.raw.string(),
           st.entries.size(), (opt.stats / "skes_available_name.txt").string());
  std::vector<NtuSplit> splits;
  for (const auto& b : benchmarks) splits.push_back(ntu_split(present, b, st.ntu120));  // validates the names first

  Report rep;
  rep.excluded = st.excluded;
  std::vector<std::unique_ptr<StagedDir>> staged;  // renamed into place once every benchmark is written
  NtuWriter nw{opt, present, pad, std::vector<float>(static_cast<std::size_t>(3) * opt.max_frames * kNtuJoints * 2), {},
               rep};
  for (std::size_t bi = 0; bi < benchmarks.size(); ++bi) {
    const DatasetMeta meta = ntu_meta(opt, st, benchmarks[bi], pad);
    stdfs::path dir = opt.out / benchmarks[bi];
    staged.push_back(std::make_unique<StagedDir>(dir));
    const stdfs::path tmp = staged.back()->temp_path();
    DatasetWriter w(tmp, meta);
    Report::Written written{dir, {}};
    for (const auto& [split, idx] : {std::pair{std::string("train"), &splits[bi].train}, {"test", &splits[bi].test}})
      written.splits.emplace_back(split, nw.write_split(w, benchmarks[bi], split, *idx));
    w.finish();
    if (!nw.bad.empty()) {
      std::string text;
      for (const auto& [name, why] : nw.bad) text += why + "\n";
      ne::fs::write_text_atomic(tmp / "skipped.txt", text);
    }
    rep.datasets.push_back(written);
  }
  for (auto& s : staged) s->commit();
  return rep;
}

}  // namespace ne::data::import
