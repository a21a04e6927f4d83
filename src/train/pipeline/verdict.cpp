#include "train/pipeline/verdict.h"

#include <cmath>

#include <fmt/format.h>

namespace ne::train {

nlohmann::json pipeline_verdict(const std::vector<std::string>& order, const StageResults& results,
                                std::int64_t val_samples) {
  struct C {
    std::string method, checkpoint;
    double acc;
  };
  const bool last = val_samples < kVerdictMinValForEpochs;  // verdict.h: too few to pick epochs
  std::vector<C> cands;
  for (const auto& name : order) {
    const auto it = results.find(name);
    if (it == results.end() || it->second.candidate.empty()) continue;
    const StageResult& r = it->second;
    if (last && r.val_acc_last) cands.push_back({r.candidate, r.expert_last.string(), *r.val_acc_last});
    else if (!last && r.val_acc) cands.push_back({r.candidate, r.expert.string(), *r.val_acc});
  }
  if (cands.size() < 2 || val_samples <= 0) return nullptr;
  std::size_t best = 0;
  for (std::size_t i = 1; i < cands.size(); ++i)
    if (cands[i].acc > cands[best].acc) best = i;  // strictly: ties keep the earlier method
  double second = -1;
  std::size_t runner = best;
  for (std::size_t i = 0; i < cands.size(); ++i)
    if (i != best && cands[i].acc > second) second = cands[i].acc, runner = i;
  const double p1 = cands[best].acc, p2 = cands[runner].acc;
  const double se = std::sqrt((p1 * (1 - p1) + p2 * (1 - p2)) / static_cast<double>(val_samples));
  nlohmann::json v = {{"choice", cands[best].method}, {"checkpoint", cands[best].checkpoint},
                      {"epoch", last ? "last" : "selected"},
                      {"val_acc", nlohmann::json::object()}, {"val_samples", val_samples},
                      {"runner_up", cands[runner].method}, {"lead", p1 - p2}, {"two_se", 2 * se},
                      {"resolved", p1 - p2 >= 2 * se}};
  for (const auto& c : cands) v["val_acc"][c.method] = c.acc;
  for (const auto& c : cands)
    if (c.method == "noiseerasar") v["noiseerasar_below"] = c.acc < p1;
  return v;
}

std::string format_verdict_md(const nlohmann::json& v) {
  if (v.is_null()) return "";
  std::string accs;
  for (auto it = v["val_acc"].begin(); it != v["val_acc"].end(); ++it)
    accs += fmt::format("{}{} {:.3f}", accs.empty() ? "" : ", ", it.key(), it.value().get<double>());
  const bool last = v.value("epoch", std::string()) == "last";
  std::string s = fmt::format("\nVerdict on the noisy validation split ({} samples{}): {}. The pipeline's answer is **{}** "
                              "(`{}`)", v["val_samples"].get<std::int64_t>(),
                              last ? fmt::format("; under {}, too few to pick epochs, so every method's last epoch",
                                                 kVerdictMinValForEpochs)
                                   : std::string(),
                              accs, v["choice"].get<std::string>(), v["checkpoint"].get<std::string>());
  if (v.value("noiseerasar_below", false))
    s += fmt::format("; NoiseEraSAR scores below it on validation, so its model is not the one to use here");
  s += ".";
  if (!v["resolved"].get<bool>())
    s += fmt::format(" But {}'s lead over the runner-up {} ({:.3f}) is under two standard errors ({:.3f}): this "
                     "validation split cannot tell them apart.", v["choice"].get<std::string>(),
                     v["runner_up"].get<std::string>(), v.value("lead", 0.0), v.value("two_se", 0.0));
  return s + "\n";
}

}  // namespace ne::train
