#include <torch/torch.h>

#include "train/methods/moco.h"

#include "common/config_fields.h"
#include "common/error.h"
#include "common/seed_streams.h"
#include "models/encoder_io.h"
#include "train/engine/observer.h"
#include "train/pretrain/encoder_eval.h"
#include "train/pretrain/views.h"

namespace ne::train {

MocoMethod::MocoMethod(const models::ModelSpec& spec, const TrainConfig& cfg, torch::Device d)
    : spec_(spec), cfg_(cfg), p_(cfg.pretrain.value_or(PretrainConfig{})), device_(d), beta1_(cfg.optim.beta1) {
  net_ = MocoNet(spec, p_, cfg.seed);
  net_->to(device_);
  opt_ = make_optimizer(net_->query_parameters(), cfg.optim);
}

void MocoMethod::set_parallel(std::shared_ptr<Parallel> p) {
  NE_CHECK(!p->multi(), ConfigError, "method moco (pretrain) does not run in a multi-process job yet: run one process");
  Method::set_parallel(std::move(p));
}

torch::Tensor MocoMethod::predict(const data::Batch& b, int) { return net_->embed(b.x.at(0).to(device_)); }

void MocoMethod::adjust_train_loader(data::LoaderOptions& o) const {
  o.augment = false;  // the loader's evaluation crop; the two views are made in train_step
  o.second_view = false;
}

void MocoMethod::begin_epoch(const EpochPlan& plan) {
  beta1_ = plan.beta1;
  set_lr(plan.lr);
}

void MocoMethod::set_lr(double lr) { set_optimizer_lr(*opt_, lr, beta1_); }

std::vector<Rng> MocoMethod::view_rngs(const data::Batch& b, int epoch, int view) const {
  const auto step = derive_seed(derive_seed(cfg_.seed, seed_stream::kPretrainViews),
                                (static_cast<std::uint64_t>(epoch) << 32) + static_cast<std::uint64_t>(b.batch_index));
  std::vector<Rng> rngs;
  const auto n = b.x.at(0).size(0);
  rngs.reserve(n);
  for (std::int64_t i = 0; i < n; ++i) rngs.emplace_back(derive_seed(step, 2 * static_cast<std::uint64_t>(i) + view));
  return rngs;
}

StepStats MocoMethod::train_step(const data::Batch& b, int epoch) {
  // only the sequences: never b.y, b.y_true or anything derived from the labels
  const auto& x = b.x.at(0);
  auto r1 = view_rngs(b, epoch, 0), r2 = view_rngs(b, epoch, 1);
  auto v1 = augment_view(x, p_, r1).to(device_), v2 = augment_view(x, p_, r2).to(device_);
  auto q = net_->query(v1);
  // the key encoder's forward (train mode) moves its BatchNorm statistics: with --nan-policy
  // skip-batch they are kept to put back if the step is skipped (with stop the run ends there)
  const bool may_skip = cfg_.nan_policy == NanPolicy::skip_batch;
  std::vector<torch::Tensor> key_stats;
  if (may_skip)
    for (auto& t : net_->encoder_k->buffers()) key_stats.push_back(t.clone());
  auto k = net_->key(v2);
  const auto [logits, target] = info_nce_logits(q, k, net_->queue);
  auto loss = torch::nn::functional::cross_entropy(logits / p_.temperature, target);
  StepStats s;
  s.samples = x.size(0);
  s.loss = loss.item<double>() * s.samples;
  // instance discrimination accuracy: the positive is the most similar key (the same logits)
  s.correct = logits.detach().argmax(1).eq(target).sum().item<std::int64_t>();
  s.skipped = !backward_and_step(loss, {opt_.get()});
  if (!s.skipped) {
    net_->momentum_update(p_.momentum);
    net_->enqueue(k);
  } else if (may_skip) {  // --nan-policy skip-batch: nothing of the run changes
    torch::NoGradGuard ng;
    auto now = net_->encoder_k->buffers();
    for (std::size_t i = 0; i < now.size(); ++i) now[i].copy_(key_stats[i]);
  }
  return s;
}

void MocoMethod::save(torch::serialize::OutputArchive& ar) {
  torch::serialize::OutputArchive o;
  opt_->save(o);
  ar.write("optim0", o);
}

void MocoMethod::load(torch::serialize::InputArchive& ar) {
  torch::serialize::InputArchive o;
  ar.read("optim0", o);
  opt_->load(o);
}

void MocoMethod::export_net(int, const std::filesystem::path& path) {
  const nlohmann::json meta = {{"method", "moco"}, {"recipe", config::section_to_json(p_)}, {"seed", cfg_.seed}, {"epochs", cfg_.epochs}, {"dataset", cfg_.dataset},
          {"window", cfg_.data.window}, {"feeder", cfg_.data.feeder}};
  models::save_encoder(path, spec_, data::modality_name(cfg_.modality), *net_->encoder_q, meta);
}

void MocoMethod::restore_net(int, const std::filesystem::path& path) {
  models::load_backbone(*net_->encoder_q, models::read_backbone_file(path));
}

nlohmann::json MocoMethod::readout(const TrainContext& ctx, int epoch) {
  const bool last = epoch + 1 == cfg_.epochs;
  const bool due = p_.knn_every > 0 && (epoch + 1) % p_.knn_every == 0;
  if (!last && !due) return nlohmann::json::object();
  auto features = [&](const torch::Tensor& x) { return net_->embed(x.to(device_)); };
  return encoder_knn_readout(features, ctx.ds, cfg_, ctx.train_positions, ctx.train_labels, p_.knn_k).to_json();
}

}  // namespace ne::train
