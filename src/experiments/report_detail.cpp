#include "experiments/report_detail.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include <fmt/format.h>

#include "common/vocabulary.h"
#include "experiments/report_tables.h"

namespace ne::experiments {
namespace {

std::string mean_std(const std::vector<double>& v) {  // fractions -> percent
  std::vector<double> pct;
  for (double x : v) pct.push_back(100 * x);
  const auto [m, sd] = mean_sd(pct);
  return v.size() < 2 ? fmt::format("{:.2f}", m) : fmt::format("{:.2f} ± {:.2f}", m, sd);
}

}  // namespace

std::string detail_markdown(const std::vector<RunInfo>& runs) {
  using Key = std::tuple<std::string, std::string, std::string, double>;  // dataset, backbone, type, ratio
  std::map<Key, std::vector<const RunInfo*>> groups;
  for (const auto& r : runs) groups[{r.dataset, r.backbone, r.noise_type, r.ratio}].push_back(&r);
  std::string s;
  for (const auto& [key, group] : groups) {
    const auto& [dataset, backbone, type, ratio] = key;
    s += fmt::format("### {} ({}), {}: every row ({} run(s))\n\n", dataset, backbone, noise_label(type, ratio), group.size());
    s += "| method | modality | model selection | test top-1 (%) | per seed |\n|---|---|---|---:|---|\n";
    // rows in the order the runs list them; values per seed
    std::vector<std::tuple<std::string, std::string, std::string>> order;
    std::map<std::tuple<std::string, std::string, std::string>, std::vector<std::pair<std::uint64_t, double>>> values;
    for (const auto* r : group)
      for (const auto& row : r->summary["rows"]) {
        const std::string method = row.at("method").get<std::string>();
        if (!r->methods.empty() && std::find(r->methods.begin(), r->methods.end(), vocab::method_group(method)) == r->methods.end())
          continue;  // a dependency (ce under npc)
        auto k = std::make_tuple(method, row.at("modality").get<std::string>(), row.at("selected").get<std::string>());
        if (!values.count(k)) order.push_back(k);
        values[k].push_back({r->seed, row.at("top1").get<double>()});
      }
    for (const auto& k : order) {
      auto v = values[k];
      std::sort(v.begin(), v.end());
      std::vector<double> xs;
      std::string per;
      for (const auto& [seed, x] : v) {
        xs.push_back(x);
        per += fmt::format("{}{}: {:.2f}", per.empty() ? "" : ", ", seed, 100 * x);
      }
      s += fmt::format("| {} | {} | {} | {} | {} |\n", std::get<0>(k), std::get<1>(k), std::get<2>(k), mean_std(xs), per);
    }
    std::vector<double> prec, rec, frac;
    for (const auto* r : group)
      if (r->summary.contains("selection")) {
        prec.push_back(r->summary["selection"]["precision"].get<double>());
        rec.push_back(r->summary["selection"]["recall"].get<double>());
        frac.push_back(r->summary["selection"]["fraction"].get<double>());
      }
    if (!prec.empty())
      s += fmt::format("\nGlobal selection (union): precision {} %, recall {} %, kept {} % of the training split.\n",
                       mean_std(prec), mean_std(rec), mean_std(frac));
    std::string walls;
    for (const auto* r : group) {
      if (!r->summary.contains("wall_s") || r->summary["wall_s"].empty()) continue;
      std::string w;
      for (const auto& [stage, sec] : r->summary["wall_s"].items())
        w += fmt::format("{}{} {:.1f} min", w.empty() ? "" : ", ", stage, sec.get<double>() / 60);
      walls += fmt::format("{}`{}`: {}", walls.empty() ? "" : "; ", r->rel, w);
    }
    if (!walls.empty()) s += "\nWall time per stage: " + walls + ".\n";
    s += "\n";
  }
  return s;
}

}  // namespace ne::experiments
