#include <torch/torch.h>

#include "train/baselines/npc/npc_method.h"

#include "models/checkpoint_io.h"
#include "common/error.h"
#include "common/fs.h"

namespace ne::train {

namespace F = torch::nn::functional;

NpcMethod::NpcMethod(NpcModel model, models::Classifier classifier, torch::Tensor alpha_prior, double beta,
                     const OptimConfig& o, torch::Device d)
    : model_(std::move(model)), classifier_(std::move(classifier)), alpha_prior_(std::move(alpha_prior)), beta_(beta),
      device_(d) {
  model_->to(d);
  classifier_->to(d);
  classifier_->train(false);
  opt_ = make_optimizer(model_->parameters(), o);
}

torch::Tensor NpcMethod::predict(const data::Batch& b, int) {
  auto x = b.x.at(0).to(device_);
  auto logits = classifier_->forward(x);
  auto post = npc_calibrated_posterior(npc_all_alphas(*model_, model_->fe->forward(x)), torch::softmax(logits, 1));
  return torch::log(post.clamp_min(1e-12));
}

void NpcMethod::begin_epoch(const EpochPlan& plan) { set_lr(plan.lr); }

void NpcMethod::reset_epoch_stats() { sums_.zero_(); }

void NpcMethod::set_lr(double lr) { set_optimizer_lr(*opt_, lr, 0.9); }

StepStats NpcMethod::train_step(const data::Batch& b, int) {
  const auto K = alpha_prior_.size(1);
  auto oh = F::one_hot(b.y, K).to(torch::kFloat).to(device_);
  auto a0 = alpha_prior_.index_select(0, b.index).to(device_);
  auto [recon, alpha] = model_->forward(b.x.at(0).to(device_), oh);
  auto l = npc_loss(recon, oh, a0, alpha, beta_);
  StepStats s;
  s.skipped = !backward_and_step(l.total, {opt_.get()});
  s.samples = b.y.size(0);
  s.loss = l.total.item<double>();  // npc_loss sums over the batch
  s.correct = recon.argmax(1).cpu().eq(b.y).sum().item<std::int64_t>();  // yhat reconstructed
  if (s.skipped) return s;
  auto a = sums_.accessor<double, 1>();
  a[0] += static_cast<double>(s.samples);
  a[1] += l.recon.item<double>();
  a[2] += l.kl.item<double>();
  return s;
}

void NpcMethod::set_train(bool train) {
  model_->train(train);
  classifier_->train(false);
}

void NpcMethod::save(torch::serialize::OutputArchive& ar) {
  torch::serialize::OutputArchive o;
  opt_->save(o);
  ar.write("optim0", o);
  ar.write("npc_epoch_sums", sums_, /*is_buffer=*/true);
}

void NpcMethod::load(torch::serialize::InputArchive& ar) {
  torch::serialize::InputArchive o;
  ar.read("optim0", o);
  opt_->load(o);
  torch::Tensor t;
  try {
    ar.read("npc_epoch_sums", t, /*is_buffer=*/true);
  } catch (const c10::Error&) {
    throw CheckpointError("npc: the resume state has no 'npc_epoch_sums' (not written by npc?)");
  }
  sums_ = t.to(torch::kDouble).clone();
}

nlohmann::json NpcMethod::epoch_info(int) const {
  auto a = sums_.accessor<double, 1>();
  const double n = std::max(1.0, a[0]);
  return {{"recon", a[1] / n}, {"kl", a[2] / n}};
}

void NpcMethod::export_net(int, const std::filesystem::path& path) {
  torch::serialize::OutputArchive ar;
  model_->save(ar);
  models::save_archive_atomic(ar, path);
}

void NpcMethod::restore_net(int, const std::filesystem::path& path) {
  try {
    torch::load(model_, path.string());
  } catch (const c10::Error& e) {
    throw CheckpointError(fmt::format("{}: unreadable NPC model: {}", path.string(), e.what_without_backtrace()));
  }
  model_->to(device_);
}

}  // namespace ne::train
