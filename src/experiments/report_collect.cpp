#include "experiments/report_collect.h"

#include <algorithm>

#include <fmt/format.h>

#include "common/error.h"
#include "common/json_util.h"
#include "common/vocabulary.h"

namespace ne::experiments {
namespace {

namespace sfs = std::filesystem;
using nlohmann::json;

void find_summaries(const sfs::path& dir, int depth, std::vector<sfs::path>& out) {
  if (sfs::exists(dir / "summary.json")) {
    out.push_back(dir);
    return;  // a run's stage folders are not runs
  }
  if (depth == 0) return;
  std::error_code ec;
  for (const auto& e : sfs::directory_iterator(dir, ec))
    if (e.is_directory()) find_summaries(e.path(), depth - 1, out);
}

// seed and backbone of a run written before summary.json had "coords"
void backfill(RunInfo& r) {
  for (const char* stage : {"ce-joint", "coteach-joint", "sop-joint", "moe"}) {
    const auto cfg = r.dir / stage / "config.json";
    if (r.seed == 0 && sfs::exists(cfg)) {
      const auto j = ne::json::read_file(cfg);
      if (j.contains("seed")) r.seed = j["seed"].get<std::uint64_t>();
      if (r.backbone.empty() && j.contains("model") && j["model"].contains("backbone"))
        r.backbone = j["model"]["backbone"].get<std::string>();
    }
    const auto res = r.dir / stage / "result.json";
    if (r.backbone.empty() && sfs::exists(res)) {
      const auto j = ne::json::read_file(res);
      if (j.contains("backbone")) r.backbone = j["backbone"].get<std::string>();
    }
  }
  if (r.backbone.empty()) r.backbone = "unknown";
}

}  // namespace

std::vector<RunInfo> collect_runs(const sfs::path& runs_dir) {
  NE_CHECK(sfs::is_directory(runs_dir), DataError, "report: runs folder {} does not exist", runs_dir.string());
  std::vector<sfs::path> dirs;
  find_summaries(runs_dir, 3, dirs);
  std::sort(dirs.begin(), dirs.end());
  std::vector<RunInfo> runs;
  for (const auto& d : dirs) {
    RunInfo r;
    r.dir = d;
    r.rel = sfs::relative(d, runs_dir).generic_string();
    if (r.rel == ".") r.rel = d.filename().string();
    const std::string what = (d / "summary.json").string();
    r.summary = ne::json::read_file(d / "summary.json");
    const auto& s = r.summary;
    NE_CHECK(s.is_object() && s.contains("rows") && s["rows"].is_array() && s.contains("noise"), DataError,
             "{}: not a run summary (no \"rows\" / \"noise\")", what);
    try {
      if (s.contains("coords")) {
        const auto& c = s["coords"];
        r.dataset = c.at("dataset").get<std::string>();
        r.backbone = c.at("backbone").get<std::string>();
        r.seed = c.at("seed").get<std::uint64_t>();
        r.noise_type = c.at("noise_type").get<std::string>();
        r.ratio = c.at("ratio").get<double>();
        for (const auto& m : c.value("methods", json::array())) r.methods.push_back(m.get<std::string>());
      } else {
        r.dataset = s.at("dataset").get<std::string>();
        r.noise_type = s["noise"].at("type").get<std::string>();
        r.ratio = s["noise"].at("ratio").get<double>();
        backfill(r);
      }
      // a grid cell: its coordinates as the grid named them (the dataset by its grid name)
      if (sfs::exists(d / "grid_cell.json")) {
        const auto cell = ne::json::read_file(d / "grid_cell.json");
        if (cell.contains("coords")) {
          const auto& c = cell["coords"];
          r.dataset = c.at("dataset").get<std::string>();
          r.backbone = c.at("backbone").get<std::string>();
          r.seed = c.at("seed").get<std::uint64_t>();
          r.methods = {c.at("method").get<std::string>()};
        }
      }
      if (r.ratio <= 0) r.noise_type = "clean";
      for (const auto& row : s["rows"]) {
        Record rec;
        rec.run = r.rel;
        rec.dataset = r.dataset;
        rec.backbone = r.backbone;
        rec.noise_type = r.noise_type;
        rec.ratio = r.ratio;
        rec.seed = r.seed;
        rec.method = row.at("method").get<std::string>();
        if (rec.method == "coteach") rec.method += "-" + row.at("modality").get<std::string>();
        rec.selected = row.at("selected").get<std::string>();
        rec.top1 = row.at("top1").get<double>();
        rec.top5 = row.at("top5").get<double>();
        // a group the run was not asked for ran as a dependency (ce under npc): not a result of this run
        if (!r.methods.empty() && std::find(r.methods.begin(), r.methods.end(), vocab::method_group(rec.method)) == r.methods.end())
          continue;
        r.records.push_back(rec);
      }
    } catch (const json::exception& e) {
      throw DataError(fmt::format("{}: malformed run summary ({})", what, e.what()));
    }
    runs.push_back(std::move(r));
  }
  return runs;
}

}  // namespace ne::experiments
