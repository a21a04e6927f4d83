#include <torch/torch.h>

#include "train/engine/method.h"

#include "train/config.h"
#include "train/engine/pair_exec.h"

namespace ne::train {

bool Method::backward_and_step(const torch::Tensor& loss, std::initializer_list<torch::optim::Optimizer*> opts,
                               const std::function<void()>& local_backward) {
  for (auto* o : opts) o->zero_grad();
  const bool finite = torch::isfinite(loss.detach()).all().item<bool>();
  // every process of a multi-process job steps or skips together (a non-finite loss anywhere
  // skips the step everywhere; with --nan-policy stop every process then stops)
  Parallel& par = parallel();
  if (par.any(!finite)) return false;
  // fp16: the scaled loss goes backward (a power of two: exact), step_scaled unscales
  const torch::Tensor back = scaler_ ? loss * scaler_->scale() : loss;
  if (par.multi()) {
    std::vector<torch::Tensor> params;
    for (auto* o : opts)
      for (auto& g : o->param_groups())
        for (auto& p : g.params()) params.push_back(p);
    // gradients averaged over the job while backward runs: identical everywhere, so the checks
    // below agree
    par.backward_and_average(back, params);
  } else if (local_backward && !scaler_) {
    local_backward();
  } else {
    back.backward();
  }
  if (scaler_) {
    step_scaled(opts);
    return true;
  }
  if (!gradients_finite(opts)) return false;
  for (auto* o : opts) o->step();
  return true;
}

bool Method::backward_and_step_pair(const torch::Tensor& loss0, torch::optim::Optimizer& opt0, const torch::Tensor& loss1,
                                    torch::optim::Optimizer& opt1, PairExecutor& exec) {
  std::function<void()> each;
  if (exec.parallel()) each = [&] { exec.run([&] { loss0.backward(); }, [&] { loss1.backward(); }); };
  return backward_and_step(loss0 + loss1, {&opt0, &opt1}, each);
}

void Method::step_scaled(std::initializer_list<torch::optim::Optimizer*> opts) {
  torch::NoGradGuard ng;
  const double inv = 1.0 / scaler_->scale();
  std::vector<torch::Tensor> finite;
  for (auto* o : opts)
    for (auto& g : o->param_groups())
      for (auto& p : g.params())
        if (p.grad().defined()) {
          p.grad().mul_(inv);
          finite.push_back(torch::isfinite(p.grad()).all());
        }
  // the gradients are averaged over the processes already: every process finds the same
  const bool overflow = !finite.empty() && !torch::stack(finite).all().item<bool>();
  scaler_->update(overflow);
  if (overflow) {
    for (auto* o : opts) o->zero_grad();
    return;
  }
  for (auto* o : opts) o->step();
}

bool Method::gradients_finite(std::initializer_list<torch::optim::Optimizer*> opts) {
  if (!skip_non_finite_) return true;
  std::vector<torch::Tensor> finite;
  for (auto* o : opts)
    for (auto& g : o->param_groups())
      for (auto& p : g.params())
        if (p.grad().defined()) finite.push_back(torch::isfinite(p.grad()).all());
  if (!finite.empty() && !torch::stack(finite).all().item<bool>()) {
    for (auto* o : opts) o->zero_grad();
    return false;
  }
  return true;
}

std::vector<torch::Tensor> net_tensors(Method& m, bool params, bool buffers) {
  std::vector<torch::Tensor> out;
  for (int k = 0; k < m.num_nets(); ++k) {
    if (params)
      for (auto& p : m.net_module(k).parameters()) out.push_back(p);
    if (buffers)
      for (auto& b : m.net_module(k).buffers()) out.push_back(b);
  }
  return out;
}

torch::Tensor per_sample_ce(const torch::Tensor& logits, const torch::Tensor& y) {
  return torch::nn::functional::cross_entropy(logits, y,
                                              torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kNone));
}

std::unique_ptr<torch::optim::Optimizer> make_optimizer(const std::vector<torch::Tensor>& params, const OptimConfig& o) {
  if (o.name == OptimizerKind::adam)
    return std::make_unique<torch::optim::Adam>(
        params, torch::optim::AdamOptions(o.lr).betas({o.beta1, o.beta2}).weight_decay(o.weight_decay));
  return std::make_unique<torch::optim::SGD>(
      params, torch::optim::SGDOptions(o.lr).momentum(o.momentum).nesterov(o.nesterov).weight_decay(o.weight_decay));
}

void set_optimizer_lr(torch::optim::Optimizer& opt, double lr, double beta1) {
  for (auto& g : opt.param_groups()) {
    g.options().set_lr(lr);
    if (auto* a = dynamic_cast<torch::optim::AdamOptions*>(&g.options())) {
      auto b = a->betas();
      a->betas({beta1, std::get<1>(b)});
    }
  }
}

}  // namespace ne::train
