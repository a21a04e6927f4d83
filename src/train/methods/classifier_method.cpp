#include <torch/torch.h>

#include "train/methods/classifier_method.h"

#include "common/rng.h"
#include "models/checkpoint_io.h"
#include "train/lr_schedule.h"

namespace ne::train {

ClassifierMethod::ClassifierMethod(const models::ModelSpec& spec, const TrainConfig& cfg, int n, torch::Device device)
    : spec_(spec), device_(device), beta1_(cfg.optim.beta1) {
  for (int k = 0; k < n; ++k) {
    torch::manual_seed(derive_seed(cfg.seed, 100 + k));  // each network its own initialisation
    auto net = models::make_classifier(spec);
    net->to(device_);
    opts_.push_back(make_optimizer(net->parameters(), cfg.optim));
    nets_.push_back(net);
  }
}

torch::Tensor ClassifierMethod::predict(const data::Batch& b, int k) { return nets_.at(k)->forward(b.x.at(0).to(device_)); }

void ClassifierMethod::begin_epoch(int, double lr, double beta1) {
  beta1_ = beta1;
  set_lr(lr);
}

void ClassifierMethod::set_lr(double lr) {
  for (auto& o : opts_) set_optimizer_lr(*o, lr, beta1_);
}

void ClassifierMethod::set_train(bool train) {
  for (auto& n : nets_) n->train(train);
}

void ClassifierMethod::save(torch::serialize::OutputArchive& ar) {
  for (std::size_t k = 0; k < opts_.size(); ++k) {
    torch::serialize::OutputArchive o;
    opts_[k]->save(o);
    ar.write("optim" + std::to_string(k), o);
  }
}

void ClassifierMethod::load(torch::serialize::InputArchive& ar) {
  for (std::size_t k = 0; k < opts_.size(); ++k) {
    torch::serialize::InputArchive o;
    ar.read("optim" + std::to_string(k), o);
    opts_[k]->load(o);
  }
}

void ClassifierMethod::export_net(int k, const std::filesystem::path& path) {
  models::save_classifier(path, spec_, *nets_.at(k));
}

void ClassifierMethod::restore_net(int k, const std::filesystem::path& path) {
  auto loaded = models::load_classifier(path, device_).second;
  torch::NoGradGuard ng;
  auto dst = nets_.at(k)->named_parameters(true);
  for (auto& p : loaded->named_parameters(true)) dst[p.key()].copy_(p.value());
  auto dbuf = nets_.at(k)->named_buffers(true);
  for (auto& b : loaded->named_buffers(true)) dbuf[b.key()].copy_(b.value());
}

StepStats CeMethod::train_step(const data::Batch& b, int) {
  auto x = b.x.at(0).to(device_);
  auto y = b.y.to(device_);
  auto logits = nets_[0]->forward(x);
  auto loss = torch::nn::functional::cross_entropy(logits, y);
  opts_[0]->zero_grad();
  loss.backward();
  opts_[0]->step();
  StepStats s;
  s.samples = y.size(0);
  s.loss = loss.item<double>() * s.samples;
  s.correct = logits.argmax(1).eq(y).sum().item<std::int64_t>();
  return s;
}

torch::Tensor small_loss_indices(const torch::Tensor& losses, double forget_rate) {
  const auto B = losses.size(0);
  const auto keep = static_cast<std::int64_t>((1.0 - forget_rate) * static_cast<double>(B));
  auto order = std::get<1>(losses.detach().sort(/*stable=*/true, /*dim=*/0, /*descending=*/false));
  return order.narrow(0, 0, std::max<std::int64_t>(keep, 1));
}

CoTeachLosses coteach_losses(const torch::Tensor& ce1, const torch::Tensor& ce2, double forget_rate) {
  CoTeachLosses r;
  r.keep1 = small_loss_indices(ce1, forget_rate);
  r.keep2 = small_loss_indices(ce2, forget_rate);
  r.loss1 = ce1.index_select(0, r.keep2).mean();
  r.loss2 = ce2.index_select(0, r.keep1).mean();
  return r;
}

CoTeachMethod::CoTeachMethod(const models::ModelSpec& spec, const TrainConfig& cfg, double tau, torch::Device d)
    : ClassifierMethod(spec, cfg, 2, d), tau_(tau), num_gradual_(cfg.method.num_gradual), exponent_(cfg.method.exponent),
      warmup_(cfg.method.warmup_epochs) {}

StepStats CoTeachMethod::train_step(const data::Batch& b, int epoch) {
  auto x = b.x.at(0).to(device_);
  auto y = b.y.to(device_);
  auto clean = b.y.eq(b.y_true).to(device_);
  auto l1 = nets_[0]->forward(x), l2 = nets_[1]->forward(x);
  auto ce1 = per_sample_ce(l1, y), ce2 = per_sample_ce(l2, y);
  const double forget = forget_rate_at(tau_, num_gradual_, exponent_, epoch, warmup_);
  auto [loss1, loss2, keep1, keep2] = coteach_losses(ce1, ce2, forget);
  opts_[0]->zero_grad();
  opts_[1]->zero_grad();
  (loss1 + loss2).backward();
  opts_[0]->step();
  opts_[1]->step();
  StepStats s;
  s.samples = y.size(0);
  s.loss = loss1.item<double>() * s.samples;
  s.correct = l1.argmax(1).eq(y).sum().item<std::int64_t>();
  s.kept = {keep1.size(0), keep2.size(0)};
  s.kept_clean = {clean.index_select(0, keep1).sum().item<std::int64_t>(),
                  clean.index_select(0, keep2).sum().item<std::int64_t>()};
  return s;
}

nlohmann::json CoTeachMethod::epoch_info(int epoch) const {
  return {{"forget_rate", forget_rate_at(tau_, num_gradual_, exponent_, epoch, warmup_)}, {"tau", tau_}};
}

}  // namespace ne::train
