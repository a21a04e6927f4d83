#include <torch/torch.h>

#include "models/recompute.h"

#include <atomic>

#include "models/autocast.h"

namespace ne::models {

namespace {

std::atomic<bool> g_recompute{false};
std::atomic<std::int64_t> g_recomputed{0};

// What the backward pass needs to run the unit again.
struct UnitCall : torch::CustomClassHolder {
  UnitFn f;
  torch::nn::Module* unit = nullptr;
  bool autocast = false;  // autocast was on in the forward
  Precision precision = Precision::fp32;
};

struct RecomputeFn : torch::autograd::Function<RecomputeFn> {
  // `anchor` requires grad, so the output does even when x does not (the first unit's input):
  // otherwise the backward pass, and with it the unit's parameter gradients, would be skipped.
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, torch::Tensor x, torch::Tensor anchor,
                               c10::intrusive_ptr<UnitCall> call) {
    (void)anchor;
    ctx->save_for_backward({x});
    ctx->saved_data["x_grad"] = x.requires_grad();
    auto y = call->f(x);  // grad mode is off in a custom function's forward: no activations kept
    ctx->saved_data["call"] = c10::IValue::make_capsule(call);
    return y;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto call = c10::static_intrusive_pointer_cast<UnitCall>(ctx->saved_data["call"].toCapsule());
    const bool x_grad = ctx->saved_data["x_grad"].toBool();
    // as in the forward: a kernel may take another path for an input that needs no gradient
    auto x = ctx->get_saved_variables().at(0).detach().requires_grad_(x_grad);
    std::vector<torch::Tensor> kept;  // the buffers as the forward left them (running statistics)
    for (const auto& b : call->unit->buffers()) kept.push_back(b.clone());
    {
      torch::AutoGradMode on(true);
      torch::Tensor y;
      {
        AutocastScope mixed(call->autocast ? call->precision : Precision::fp32, x.device().type());
        y = call->f(x);
      }
      torch::autograd::backward({y}, {grads.at(0)});  // parameter gradients accumulate here
      ++g_recomputed;
    }
    // after the backward: BatchNorm's backward holds the running statistics it saw (version-checked)
    torch::NoGradGuard ng;
    auto bufs = call->unit->buffers();
    for (std::size_t i = 0; i < bufs.size(); ++i) bufs[i].copy_(kept[i]);
    return {x_grad ? x.grad() : torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

void set_recompute(bool on) { g_recompute = on; }
bool recompute_enabled() { return g_recompute; }
std::int64_t units_recomputed() { return g_recomputed; }

torch::Tensor recomputed(torch::nn::Module& unit, const UnitFn& f, const torch::Tensor& x) {
  if (!g_recompute || !unit.is_training() || !torch::GradMode::is_enabled()) return f(x);
  auto call = c10::make_intrusive<UnitCall>();
  call->f = f;
  call->unit = &unit;
  call->autocast = autocast_on(x);
  call->precision = forward_precision();
  auto anchor = torch::empty({0}, x.options().dtype(torch::kFloat)).requires_grad_(true);
  return RecomputeFn::apply(x, anchor, call);
}

}  // namespace ne::models
