#include <torch/torch.h>

#include "train/select/selector.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include "common/error.h"
#include "train/engine/shard_scoring.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "models/checkpoint_io.h"
#include "train/engine/trainer.h"
#include "train/engine/loaders.h"
#include "models/autocast.h"
#include "train/engine/device.h"
#include "train/engine/method.h"
#include "train/engine/progress.h"

namespace ne::train {

std::vector<std::int64_t> union_of_smallest(const std::vector<std::vector<float>>& losses, double keep,
                                            std::vector<std::vector<std::int64_t>>* per_modality,
                                            const std::vector<std::int64_t>* labels) {
  NE_CHECK(!losses.empty(), Error, "selection needs at least one modality");
  const std::size_t N = losses[0].size();
  NE_CHECK(!labels || labels->size() == N, Error, "selection: {} labels for {} samples", labels ? labels->size() : 0, N);
  // the groups ranked separately: every sample (one group), or one group per label
  std::vector<std::vector<std::int64_t>> groups(1);
  if (labels) {
    std::map<std::int64_t, std::size_t> slot;
    groups.clear();
    for (std::size_t i = 0; i < N; ++i) {
      auto [it, fresh] = slot.emplace((*labels)[i], groups.size());
      if (fresh) groups.emplace_back();
      groups[it->second].push_back(static_cast<std::int64_t>(i));
    }
  } else {
    groups[0].resize(N);
    std::iota(groups[0].begin(), groups[0].end(), 0);
  }
  std::vector<char> in(N, 0);
  for (const auto& l : losses) {
    NE_CHECK(l.size() == N, Error, "selection: modalities scored different sample counts");
    std::vector<std::int64_t> kept;
    for (auto order : groups) {
      std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return l[a] < l[b]; });
      order.resize(static_cast<std::size_t>(keep * static_cast<double>(order.size())));
      kept.insert(kept.end(), order.begin(), order.end());
    }
    for (auto i : kept) in[i] = 1;
    if (per_modality) {
      std::sort(kept.begin(), kept.end());
      per_modality->push_back(kept);
    }
  }
  std::vector<std::int64_t> out;
  for (std::size_t i = 0; i < N; ++i)
    if (in[i]) out.push_back(static_cast<std::int64_t>(i));
  return out;
}

std::vector<std::int64_t> kept_by_votes(const std::vector<std::vector<std::int64_t>>& per_modality, std::int64_t n,
                                        int min_votes) {
  NE_CHECK(min_votes >= 1 && min_votes <= static_cast<int>(per_modality.size()), ConfigError,
           "select min_votes {} must be in [1, {}] (the number of modalities)", min_votes, per_modality.size());
  std::vector<int> votes(static_cast<std::size_t>(n), 0);
  for (const auto& kept : per_modality)
    for (auto i : kept) ++votes.at(static_cast<std::size_t>(i));
  std::vector<std::int64_t> out;
  for (std::int64_t i = 0; i < n; ++i)
    if (votes[static_cast<std::size_t>(i)] >= min_votes) out.push_back(i);
  return out;
}

double residual_noise_rate(std::int64_t n, double noise_rate, std::int64_t clean) {
  NE_CHECK(n >= 0 && clean >= 0 && clean <= n, Error, "residual noise: a clean set of {} of {} samples", clean, n);
  NE_CHECK(std::isfinite(noise_rate) && noise_rate >= 0 && noise_rate <= 1, Error,
           "residual noise: noise rate {} is outside [0, 1]", noise_rate);
  if (clean == 0) return 0.0;
  const double wrong = static_cast<double>(n) * noise_rate - static_cast<double>(n - clean);
  return std::max(0.0, wrong) / static_cast<double>(clean);
}

void to_json(nlohmann::json& j, SelectCriterion c) { j = to_string(c); }
void from_json(const nlohmann::json& j, SelectCriterion& c) {
  const auto s = j.get<std::string>();
  if (s == "loss") c = SelectCriterion::loss;
  else if (s == "knn") c = SelectCriterion::knn;
  else if (s == "loss+knn") c = SelectCriterion::loss_knn;
  else NE_CHECK(false, ConfigError, "select criterion \"{}\": expected loss | knn | loss+knn", s);
}
std::string to_string(SelectCriterion c) {
  return c == SelectCriterion::loss ? "loss" : c == SelectCriterion::knn ? "knn" : "loss+knn";
}

std::vector<float> selection_scores(const std::vector<float>& loss, const std::vector<float>* agreement, SelectCriterion c) {
  if (c == SelectCriterion::loss) return loss;
  NE_CHECK(agreement && agreement->size() == loss.size(), Error, "selection_scores: {} agreements for {} losses",
           agreement ? agreement->size() : 0, loss.size());
  const std::size_t N = loss.size();
  // percentile ranks in [0, 1): ties share the lowest rank of their group
  auto ranks = [N](const std::vector<float>& v) {
    std::vector<std::size_t> order(N);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
    std::vector<float> r(N);
    for (std::size_t i = 0; i < N; ++i)
      r[order[i]] = i > 0 && v[order[i]] == v[order[i - 1]] ? r[order[i - 1]] : static_cast<float>(i) / N;
    return r;
  };
  const auto loss_rank = ranks(loss);
  std::vector<float> neg(N);
  for (std::size_t i = 0; i < N; ++i) neg[i] = -(*agreement)[i];
  const auto agree_rank = ranks(neg);
  std::vector<float> out(N);
  for (std::size_t i = 0; i < N; ++i)
    // knn: the agreement first, the loss breaking its (many: k + 1 values) ties
    out[i] = c == SelectCriterion::knn ? agree_rank[i] + loss_rank[i] / (N + 1.0f) : 0.5f * (agree_rank[i] + loss_rank[i]);
  return out;
}

bool selection_is_current(const SelectConfig& sc, nlohmann::json* report_out) {
  const auto report = sc.out_dir / "select_report.json", clean = sc.out_dir / "clean_indices.npy";
  if (!std::filesystem::exists(report) || !std::filesystem::exists(clean)) return false;
  const auto t = std::filesystem::last_write_time(clean);
  auto newer = [&](const std::filesystem::path& f) {
    return !std::filesystem::exists(f) || std::filesystem::last_write_time(f) > t;
  };
  for (const auto& [m, e] : sc.experts)
    if (newer(e.checkpoint) || (sc.criterion != SelectCriterion::loss && newer(e.knn_agreement))) return false;
  auto old = json::read_file(report);
  const bool same = old.value("keep", -1.0) == sc.keep && old.value("per_class", false) == sc.per_class &&
                    old.value("criterion", std::string("loss")) == to_string(sc.criterion) &&
                    old.value("min_votes", 1) == sc.min_votes;
  if (same && report_out) *report_out = std::move(old);
  return same;
}

namespace {

// Each expert's per-sample cross-entropy on every training sample, losses[m][split position]. A
// multi-process job scores disjoint batches per process and gathers the rows (score_all), so every
// process selects from every sample's loss, as one process does.
std::vector<std::vector<float>> score_experts(Parallel& par, std::vector<models::Classifier>& nets, data::Loader& loader,
                                              std::int64_t N, const torch::Device& device) {
  const std::size_t M = nets.size();
  std::vector<std::vector<float>> losses(M, std::vector<float>(N, 0.f));
  const int W = par.world_size();
  Progress prog("[select] scoring", (loader.batches_per_epoch() + W - 1 - par.rank()) / W);
  std::int64_t done = 0, seen = 0;
  // rows: the split position, then each expert's loss
  const auto all = score_all(par, loader, [&](const data::Batch& b) {
    auto y = b.y.to(device);
    std::vector<torch::Tensor> cols{b.index.to(torch::kDouble).unsqueeze(1)};
    for (std::size_t m = 0; m < M; ++m)
      cols.push_back(per_sample_ce(nets[m]->forward(b.x[m].to(device)), y).to(torch::kCPU).to(torch::kDouble).unsqueeze(1));
    seen += b.index.size(0);
    prog.update(++done, seen, "");
    return torch::cat(cols, 1);
  }, static_cast<std::int64_t>(1 + M));
  auto a = all.accessor<double, 2>();
  for (std::int64_t r = 0; r < all.size(0); ++r)
    for (std::size_t m = 0; m < M; ++m)
      losses[m][static_cast<std::int64_t>(a[r][0])] = static_cast<float>(a[r][1 + m]);
  prog.finish(fmt::format("{} samples x {} experts{}", all.size(0), M,
                          W > 1 ? fmt::format(" ({} scored here)", seen) : std::string()));
  return losses;
}

// Criterion knn / loss+knn: each modality's losses become the scores that rank it (selection_scores).
void rank_with_knn(const SelectConfig& sc, std::vector<std::vector<float>>& losses, std::int64_t N) {
  if (sc.criterion == SelectCriterion::loss) return;
  std::size_t row = 0;
  for (const auto& [m, e] : sc.experts) {
    NE_CHECK(!e.knn_agreement.empty(), ConfigError, "select criterion {} needs a kNN agreement file for {}",
             to_string(sc.criterion), data::modality_name(m));
    const auto agreement = npy::load<float>(e.knn_agreement);
    NE_CHECK(static_cast<std::int64_t>(agreement.size()) == N, DataError, "{}: {} rows for a training split of {}",
             e.knn_agreement.string(), agreement.size(), N);
    losses[row] = selection_scores(losses[row], &agreement, sc.criterion);
    ++row;
  }
}

// select_report.json: the clean set's, the union's, each vote count's and each modality's size,
// precision and recall against the true labels, and the modalities' pairwise overlaps.
nlohmann::json selection_report(const SelectConfig& sc, const TrainConfig& cfg, const data::Dataset& ds, double keep,
                                const std::vector<std::int64_t>& noisy, const std::vector<std::int64_t>& truth,
                                const std::vector<std::int64_t>& clean,
                                const std::vector<std::vector<std::int64_t>>& per) {
  const auto N = static_cast<std::int64_t>(truth.size());  // the training split's size
  const auto mods = sc.experts.modalities();
  auto stats = [&](const std::vector<std::int64_t>& idx) {
    std::int64_t ok = 0, total_clean = 0;
    for (auto i : idx) ok += noisy[i] == truth[i];
    for (std::int64_t i = 0; i < N; ++i) total_clean += noisy[i] == truth[i];
    return nlohmann::json{{"size", idx.size()}, {"fraction", double(idx.size()) / N},
                          {"precision", idx.empty() ? 0.0 : double(ok) / idx.size()},
                          {"recall", total_clean ? double(ok) / total_clean : 0.0}};
  };
  nlohmann::json report = {{"dataset", ds.meta().name}, {"labels", cfg.labels}, {"keep", keep}, {"per_class", sc.per_class},
                           {"criterion", to_string(sc.criterion)}, {"min_votes", sc.min_votes}, {"scored", N},
                           {"scoring", "eval mode, no augmentation, test-time centre crop, every training sample"},
                           {"per_modality", nlohmann::json::object()}, {"clean", stats(clean)},
                           {"by_votes", nlohmann::json::array()},
                           {"noisy_label_fraction", 1.0 - [&] {
                              std::int64_t ok = 0;
                              for (std::int64_t i = 0; i < N; ++i) ok += noisy[i] == truth[i];
                              return double(ok) / std::max<std::int64_t>(1, N);
                            }()}};
  for (int v = 1; v <= static_cast<int>(per.size()); ++v) {  // kept by at least v modalities
    auto s = stats(kept_by_votes(per, N, v));
    s["min_votes"] = v;
    report["by_votes"].push_back(s);
  }
  report["union"] = report["by_votes"][0];  // kept by at least one modality
  report["union"].erase("min_votes");
  for (std::size_t m = 0; m < mods.size(); ++m) {
    auto s = stats(per[m]);
    s["expert"] = sc.experts.at(mods[m]).checkpoint.string();
    report["per_modality"][data::modality_name(mods[m])] = s;
  }
  nlohmann::json overlap = nlohmann::json::object();
  for (std::size_t a = 0; a < mods.size(); ++a)
    for (std::size_t b = a + 1; b < mods.size(); ++b) {
      std::vector<std::int64_t> inter;
      std::set_intersection(per[a].begin(), per[a].end(), per[b].begin(), per[b].end(), std::back_inserter(inter));
      overlap[std::string(data::modality_name(mods[a])) + "&" + data::modality_name(mods[b])] = inter.size();
    }
  report["overlap"] = overlap;
  return report;
}

}  // namespace

nlohmann::json Selector::run() {
  const auto& cfg = cfg_;
  const auto& sc = sc_;
  NE_CHECK(!sc.experts.empty(), ConfigError, "selection needs at least one expert");
  NE_CHECK(sc.min_votes >= 1 && sc.min_votes <= static_cast<int>(sc.experts.size()), ConfigError,
           "select min_votes {} must be in [1, {}] (the number of experts)", sc.min_votes, sc.experts.size());
  const auto device = parse_device(cfg.device);
  models::apply_precision(cfg.precision_value(), device);  // the experts score in the run's precision
  data::Dataset ds(cfg.dataset);
  const auto& split = ds.split("train");
  const auto noisy = training_labels(ds, cfg.labels);
  const double keep = sc.keep >= 0 ? sc.keep : 1.0 - label_noise_ratio(ds, cfg.labels);
  NE_CHECK(keep > 0 && keep <= 1, ConfigError, "keep fraction must be in (0, 1], got {}", keep);
  const auto mods = sc.experts.modalities();
  std::vector<models::Classifier> nets;
  for (const auto& [m, e] : sc.experts) {
    auto net = models::load_classifier(e.checkpoint, device).second;
    net->train(false);
    nets.push_back(net);
  }
  auto lo = loader_options(cfg, false, mods);  // eval: no augmentation, centre crop, every sample
  data::Loader loader(split, ds.meta().layout, lo, noisy);
  const auto N = split.size();
  auto losses = score_experts(*proc_.parallel, nets, loader, N, device);
  rank_with_knn(sc, losses, N);
  std::vector<std::vector<std::int64_t>> per;
  auto clean = union_of_smallest(losses, keep, &per, sc.per_class ? &noisy : nullptr);
  if (sc.min_votes != 1) clean = kept_by_votes(per, N, sc.min_votes);
  const auto report = selection_report(sc, cfg, ds, keep, noisy, split.labels(), clean, per);
  if (proc_.writes()) {
    fs::ensure_dir(sc.out_dir);
    npy::save(sc.out_dir / "clean_indices.npy", clean);
    json::write_file(sc.out_dir / "select_report.json", report);
  }
  proc_.parallel->barrier();  // rank 0's clean set is on disk before any rank reads it
  NE_LOG_INFO("[select] kept {} of {} samples ({:.1f}%), precision {:.3f}, recall {:.3f} -> {}", clean.size(), N,
              100.0 * clean.size() / N, report["clean"]["precision"].get<double>(),
              report["clean"]["recall"].get<double>(), (sc.out_dir / "clean_indices.npy").string());
  return report;
}

}  // namespace ne::train
