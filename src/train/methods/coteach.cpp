#include <torch/torch.h>

#include "train/methods/coteach.h"

#include "common/error.h"
#include "common/npy.h"
#include "train/select/noise_rate_observer.h"

namespace ne::train {

torch::Tensor small_loss_indices(const torch::Tensor& losses, double forget_rate) {
  const auto B = losses.size(0);
  const auto keep = static_cast<std::int64_t>((1.0 - forget_rate) * static_cast<double>(B));
  auto order = std::get<1>(losses.detach().sort(/*stable=*/true, /*dim=*/0, /*descending=*/false));
  return order.narrow(0, 0, std::max<std::int64_t>(keep, 1));
}

torch::Tensor debiased_rank(const torch::Tensor& logits, const torch::Tensor& y, const torch::Tensor& ce, int groups) {
  auto p = torch::softmax(logits.detach().to(torch::kFloat), 1);
  auto rank = ce.detach().to(torch::kFloat).clone();
  const auto G = std::max(groups, 1);
  for (int g = 0; g < G; ++g) {
    auto rows = torch::arange(g, p.size(0), G, torch::TensorOptions().dtype(torch::kLong).device(p.device()));
    auto pbar = p.index_select(0, rows).mean(0);
    rank.index_add_(0, rows, pbar.index_select(0, y.index_select(0, rows)).clamp_min(1e-12).log());
  }
  return rank;
}

CoTeachLosses coteach_losses(const torch::Tensor& ce1, const torch::Tensor& ce2, double forget_rate, int groups,
                             const torch::Tensor& rank1, const torch::Tensor& rank2) {
  const auto& k1src = rank1.defined() ? rank1 : ce1;
  const auto& k2src = rank2.defined() ? rank2 : ce2;
  CoTeachLosses r;
  if (groups <= 1) {
    r.keep1 = small_loss_indices(k1src, forget_rate);
    r.keep2 = small_loss_indices(k2src, forget_rate);
    r.loss1 = ce1.index_select(0, r.keep2).mean();
    r.loss2 = ce2.index_select(0, r.keep1).mean();
    return r;
  }
  std::vector<torch::Tensor> k1, k2, l1, l2;
  for (int g = 0; g < groups; ++g) {
    auto rows = torch::arange(g, ce1.size(0), groups, torch::TensorOptions().dtype(torch::kLong).device(ce1.device()));
    auto c1 = ce1.index_select(0, rows), c2 = ce2.index_select(0, rows);
    auto s1 = small_loss_indices(k1src.index_select(0, rows), forget_rate);
    auto s2 = small_loss_indices(k2src.index_select(0, rows), forget_rate);
    k1.push_back(rows.index_select(0, s1));
    k2.push_back(rows.index_select(0, s2));
    l1.push_back(c1.index_select(0, s2).mean());
    l2.push_back(c2.index_select(0, s1).mean());
  }
  r.keep1 = torch::cat(k1);
  r.keep2 = torch::cat(k2);
  r.loss1 = torch::stack(l1).mean();
  r.loss2 = torch::stack(l2).mean();
  return r;
}

torch::Tensor knn_label_nll(const std::filesystem::path& file, std::int64_t rows, int k, int num_classes) {
  NE_CHECK(k >= 1 && num_classes >= 2, ConfigError, "method.small_loss_knn: knn_k {} and {} classes", k, num_classes);
  const auto a = npy::load<float>(file);
  NE_CHECK(static_cast<std::int64_t>(a.size()) == rows, DataError,
           "{}: {} kNN agreements for a training split of {} rows (method.small_loss_knn)", file.string(), a.size(), rows);
  for (std::size_t i = 0; i < a.size(); ++i)
    NE_CHECK(a[i] >= 0.0f && a[i] <= 1.0f, DataError, "{}: row {}: kNN agreement {} is not in [0, 1]", file.string(), i,
             a[i]);
  const auto t = torch::tensor(a, torch::kDouble);
  return (-((t * k + 1) / double(k + num_classes)).log()).to(torch::kFloat);
}

CoTeachMethod::CoTeachMethod(const models::ModelSpec& spec, const TrainConfig& cfg, torch::Device d,
                             std::int64_t train_rows)
    : ClassifierMethod(spec, cfg, 2, d), estimate_tau_(cfg.method.forget_rate.is_auto()),
      groups_(cfg.method.small_loss_groups), debias_(cfg.method.small_loss_debias) {
  if (!cfg.method.small_loss_knn.empty()) {
    knn_nll_ = knn_label_nll(cfg.method.small_loss_knn, train_rows, cfg.method.knn_k, spec.num_classes).to(d);
    knn_weight_ = cfg.method.knn_weight;
  }
}

bool CoTeachMethod::set_parallel_nets(bool on) {
  if (on != pair_->parallel()) pair_ = std::make_unique<PairExecutor>(on);
  return true;
}

std::vector<std::shared_ptr<TrainObserver>> CoTeachMethod::observers() const {
  if (!estimate_tau_) return {};
  return {std::make_shared<NoiseRateObserver>()};
}

void CoTeachMethod::begin_epoch(const EpochPlan& plan) {
  ClassifierMethod::begin_epoch(plan);
  plan_ = plan;
}

StepStats CoTeachMethod::train_step(const data::Batch& b, int) {
  auto x = b.x.at(0).to(device_);
  auto y = b.y.to(device_);
  auto clean = b.y.eq(b.y_true).to(device_);
  torch::Tensor l1, l2;
  pair_->run([&] { l1 = nets_[0]->forward(x); }, [&] { l2 = nets_[1]->forward(x); });
  auto ce1 = per_sample_ce(l1, y), ce2 = per_sample_ce(l2, y);
  torch::Tensor r1, r2;
  if (debias_) {
    r1 = debiased_rank(l1, y, ce1, groups_);
    r2 = debiased_rank(l2, y, ce2, groups_);
  }
  if (knn_nll_.defined()) {  // the neighbours' vote on the label, the same for both networks
    const auto knn = knn_weight_ * knn_nll_.index_select(0, b.index.to(device_));
    r1 = (r1.defined() ? r1 : ce1.detach()) + knn;
    r2 = (r2.defined() ? r2 : ce2.detach()) + knn;
  }
  auto [loss1, loss2, keep1, keep2] = coteach_losses(ce1, ce2, plan_.forget_rate, groups_, r1, r2);
  StepStats s;
  s.skipped = !backward_and_step_pair(loss1, *opts_[0], loss2, *opts_[1], *pair_);
  s.samples = y.size(0);
  s.loss = loss1.item<double>() * s.samples;
  s.correct = l1.argmax(1).eq(y).sum().item<std::int64_t>();
  if (s.skipped) return s;  // the epoch's kept-set statistics count updates only
  auto acc = stats_.accessor<std::int64_t, 1>();
  acc[0] += s.samples;
  acc[1] += keep1.size(0);
  acc[2] += keep2.size(0);
  acc[3] += clean.index_select(0, keep1).sum().item<std::int64_t>();
  acc[4] += clean.index_select(0, keep2).sum().item<std::int64_t>();
  return s;
}

void CoTeachMethod::reset_epoch_stats() { stats_.zero_(); }

void CoTeachMethod::reduce_epoch_stats(Parallel& p) { p.allreduce_sum(stats_); }

void CoTeachMethod::save(torch::serialize::OutputArchive& ar) {
  ClassifierMethod::save(ar);
  ar.write("coteach_epoch_stats", stats_, /*is_buffer=*/true);
}

void CoTeachMethod::load(torch::serialize::InputArchive& ar) {
  ClassifierMethod::load(ar);
  torch::Tensor t;
  try {
    ar.read("coteach_epoch_stats", t, /*is_buffer=*/true);
  } catch (const c10::Error&) {
    throw CheckpointError("coteach: the resume state has no 'coteach_epoch_stats' (not written by coteach?)");
  }
  NE_CHECK(t.numel() == stats_.numel(), CheckpointError, "coteach: 'coteach_epoch_stats' has {} entries, expected {}",
           t.numel(), stats_.numel());
  stats_ = t.to(torch::kLong).clone();
}

nlohmann::json CoTeachMethod::epoch_info(int) const {
  auto a = stats_.accessor<std::int64_t, 1>();
  const double seen = static_cast<double>(std::max<std::int64_t>(1, a[0]));
  return {{"forget_rate", plan_.forget_rate},
          {"tau", plan_.noise_rate},
          {"kept_fraction", {a[1] / seen, a[2] / seen}},
          {"kept_precision", {double(a[3]) / std::max<std::int64_t>(1, a[1]), double(a[4]) / std::max<std::int64_t>(1, a[2])}}};
}

}  // namespace ne::train
