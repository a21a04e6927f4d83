#include <torch/torch.h>

#include "train/methods/sop.h"

#include "common/error.h"
#include "common/rng.h"
#include "common/seed_streams.h"

#include <fmt/ranges.h>

namespace ne::train {

namespace F = torch::nn::functional;

SopLoss sop_loss(const torch::Tensor& logits, const torch::Tensor& y, const torch::Tensor& u_b,
                 const torch::Tensor& v_b, double balance_weight) {
  const auto K = logits.size(1);
  const auto B = static_cast<double>(logits.size(0));
  auto onehot = F::one_hot(y, K).to(logits.scalar_type());
  // U lives on the labelled entry only, V on the others; both clamped to [0, 1].
  auto U = torch::clamp(u_b * u_b * onehot, 0.0, 1.0);
  auto V = torch::clamp(v_b * v_b * (1.0 - onehot), 0.0, 1.0);
  // Corrected prediction: V under stop-gradient, so the CE term never trains v.
  auto p = torch::softmax(logits, 1);
  auto pc = torch::clamp(p + U - V.detach(), 1e-4);
  pc = F::normalize(pc, F::NormalizeFuncOptions().p(1).dim(1).eps(1e-4));
  pc = torch::clamp(pc, 1e-4, 1.0);
  SopLoss r;
  r.ce = -(onehot * torch::log(pc)).sum(1).mean();
  // Reconstruction: the network enters only as its detached hard prediction.
  auto hard = F::one_hot(logits.detach().argmax(1), K).to(logits.scalar_type());
  r.mse = (hard + U - V - onehot).pow(2).sum() / B;
  r.total = r.ce + r.mse;
  if (balance_weight > 0) {
    auto avg = torch::clamp(pc.mean(0), 1e-4, 1.0);
    r.balance = -(torch::log(avg) / static_cast<double>(K)).sum();
    r.total = r.total + balance_weight * r.balance;
  } else {
    r.balance = torch::zeros({}, logits.options());
  }
  return r;
}

torch::Tensor sop_consistency_loss(const torch::Tensor& weak_logits, const torch::Tensor& strong_logits) {
  auto p = torch::softmax(weak_logits.detach(), 1);
  auto logp = torch::log_softmax(weak_logits.detach(), 1);
  return (p * (logp - torch::log_softmax(strong_logits, 1))).sum(1).mean();
}

SopMethod::SopMethod(const models::ModelSpec& spec, const TrainConfig& cfg, const SopOptions& o, torch::Device d)
    : ClassifierMethod(spec, cfg, 1, d), o_(o) {
  NE_CHECK(o.num_samples > 0, ConfigError, "sop: the training split is empty");
  NE_CHECK(o.lr_u > 0 && o.lr_v > 0, ConfigError, "sop: method.lr_u and method.lr_v must be > 0 (got {}, {})", o.lr_u,
           o.lr_v);
  NE_CHECK(o.balance >= 0, ConfigError, "sop: method.sop_balance must be >= 0, got {}", o.balance);
  NE_CHECK(o.consistency >= 0, ConfigError, "sop: method.sop_consistency must be >= 0, got {}", o.consistency);
  NE_CHECK(o.warmup_epochs >= 0, ConfigError, "sop: method.warmup_epochs must be >= 0, got {}", o.warmup_epochs);
  torch::manual_seed(derive_seed(cfg.seed, seed_stream::kSopParams));
  auto opts = torch::TensorOptions().dtype(torch::kFloat32).device(d);
  u_ = torch::empty({o.num_samples, 1}, opts).normal_(0.0, o.init_std).set_requires_grad(true);
  v_ = torch::empty({o.num_samples, spec.num_classes}, opts).normal_(0.0, o.init_std).set_requires_grad(true);
  auto sgd = [](const torch::Tensor& t, double lr) {
    return std::make_unique<torch::optim::SGD>(std::vector<torch::Tensor>{t},
                                               torch::optim::SGDOptions(lr).momentum(0).weight_decay(0));
  };
  opt_u_ = sgd(u_, o.lr_u);
  opt_v_ = sgd(v_, o.lr_v);
}

StepStats SopMethod::train_step(const data::Batch& b, int epoch) {
  auto x = b.x.at(0).to(device_);
  auto y = b.y.to(device_);
  auto idx = b.index.to(device_);
  NE_CHECK(idx.numel() == 0 || idx.max().item<std::int64_t>() < o_.num_samples, DataError,
           "sop: batch index {} outside the {} per-sample parameters", idx.max().item<std::int64_t>(), o_.num_samples);
  torch::Tensor logits, strong;
  if (o_.consistency > 0) {
    NE_CHECK(!b.x2.empty(), Error, "sop: method.sop_consistency > 0 but the batch has no second view");
    // both views in one forward, as the reference does (BatchNorm sees both)
    auto both = nets_[0]->forward(torch::cat({x, b.x2.at(0).to(device_)}));
    logits = both.narrow(0, 0, x.size(0));
    strong = both.narrow(0, x.size(0), x.size(0));
  } else {
    logits = nets_[0]->forward(x);
  }
  const bool warmup = epoch < o_.warmup_epochs;  // u, v enter as constants and are not stepped
  auto u_b = u_.index_select(0, idx), v_b = v_.index_select(0, idx);
  if (warmup) u_b = u_b.detach(), v_b = v_b.detach();
  auto l = sop_loss(logits, y, u_b, v_b, o_.balance);
  if (strong.defined()) l.total = l.total + o_.consistency * sop_consistency_loss(logits, strong);
  StepStats s;
  s.skipped = warmup ? !backward_and_step(l.total, {opts_[0].get()})
                     : !backward_and_step(l.total, {opts_[0].get(), opt_u_.get(), opt_v_.get()});
  s.samples = y.size(0);
  s.loss = l.total.item<double>() * s.samples;
  s.correct = logits.argmax(1).eq(y).sum().item<std::int64_t>();
  return s;
}

void SopMethod::save(torch::serialize::OutputArchive& ar) {
  ClassifierMethod::save(ar);
  ar.write("sop_u", u_.detach().cpu(), /*is_buffer=*/true);
  ar.write("sop_v", v_.detach().cpu(), /*is_buffer=*/true);
  torch::serialize::OutputArchive ou, ov;
  opt_u_->save(ou);
  opt_v_->save(ov);
  ar.write("optim_u", ou);
  ar.write("optim_v", ov);
}

void SopMethod::load(torch::serialize::InputArchive& ar) {
  ClassifierMethod::load(ar);
  for (auto [key, dst] : {std::pair<const char*, torch::Tensor*>{"sop_u", &u_}, {"sop_v", &v_}}) {
    torch::Tensor t;
    try {
      ar.read(key, t, /*is_buffer=*/true);
    } catch (const c10::Error&) {
      throw CheckpointError(fmt::format("sop: the resume state has no '{}' (not written by the sop method?)", key));
    }
    NE_CHECK(t.sizes() == dst->sizes(), CheckpointError, "sop: '{}' in the resume state has shape {}, expected {}", key,
             fmt::join(t.sizes(), "x"), fmt::join(dst->sizes(), "x"));
    torch::NoGradGuard ng;
    dst->copy_(t);
  }
  torch::serialize::InputArchive iu, iv;
  ar.read("optim_u", iu);
  ar.read("optim_v", iv);
  opt_u_->load(iu);
  opt_v_->load(iv);
}

nlohmann::json SopMethod::epoch_info(int) const {
  torch::NoGradGuard ng;
  // Mean magnitude of the learned noise terms: how much label correction SOP applies.
  return {{"u2_mean", u_.pow(2).clamp(0, 1).mean().item<double>()},
          {"v2_mean", v_.pow(2).clamp(0, 1).mean().item<double>()},
          {"lr_u", o_.lr_u}, {"lr_v", o_.lr_v}};
}

}  // namespace ne::train
