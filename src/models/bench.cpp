#include <torch/torch.h>
#if __has_include(<torch/csrc/autograd/profiler_legacy.h>)
#include <torch/csrc/autograd/profiler_legacy.h>
#define NE_HAVE_RECORD_PROFILE 1
#endif

#include "models/bench.h"

#include <sys/resource.h>

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <chrono>
#include <functional>

#include "common/error.h"
#include "models/autocast.h"
#include "models/recompute.h"
#include "models/topo_product.h"

namespace ne::models {
namespace {

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

}  // namespace

double mm_gflops_per_s(Precision p, const torch::Device& device, int64_t n, int reps) {
  const auto dtype = p == Precision::bf16 ? torch::kBFloat16 : p == Precision::fp16 ? torch::kHalf : torch::kFloat;
  torch::InferenceMode g;
  auto gen = at::make_generator<at::CPUGeneratorImpl>(7);  // seeded: the same matrices every run
  auto a = torch::randn({n, n}, gen).to(device, dtype), b = torch::randn({n, n}, gen).to(device, dtype);
  auto sync = [&] {
    if (device.is_cuda()) torch::cuda::synchronize();
  };
  auto c = torch::mm(a, b);
  sync();
  double best = 1e30;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    torch::mm_out(c, a, b);
    sync();
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return 2.0 * n * n * n / best / 1e9;
}

BenchReport run_bench(const BenchOptions& o) {
  NE_CHECK(o.batch >= 1 && o.frames >= 4 && o.steps >= 1 && o.warmup >= 0, ConfigError,
           "--batch >= 1, --frames >= 4, --steps >= 1, --warmup >= 0 required");
  NE_CHECK(o.mode == "infer" || o.mode == "train" || o.mode == "both", ConfigError, "--mode must be infer, train or both");
  const auto& spec = o.spec;
  const int batch = o.batch, frames = o.frames, steps = o.steps, warmup = o.warmup;
  const std::string& mode = o.mode;
  torch::Device device(o.device);
  NE_CHECK(!device.is_cuda() || torch::cuda::is_available(), ConfigError, "--device cuda: no CUDA device in this build");
  const Precision precision = apply_precision(o.precision, device);
  NE_CHECK(precision != Precision::fp16 || o.mode == "infer", ConfigError,
           "bench --precision fp16: bench's training loop has no loss scaler (train, moe and run train fp16 with "
           "one); use --mode infer, or bf16");
  auto model = models::make_classifier(spec);
  const double macs = static_cast<double>(models::macs_per_sample(*model, spec, frames));
  model->to(device);
  auto x = torch::randn({batch, spec.in_channels, frames, spec.layout.num_joints, spec.persons}, torch::TensorOptions().device(device));
  auto labels = torch::randint(spec.num_classes, {batch}, torch::TensorOptions().dtype(torch::kLong).device(device));
  auto sync = [&] {
    if (device.is_cuda()) torch::cuda::synchronize();
  };
  BenchReport rep;
  auto& results = rep.results;
  auto timed = [&](const std::string& m, const std::function<void()>& step, double flop_factor) {
    for (int i = 0; i < warmup; ++i) step();
    sync();
#ifdef NE_HAVE_RECORD_PROFILE
    std::unique_ptr<torch::autograd::profiler::RecordProfile> prof;
    if (!o.profile.empty()) prof = std::make_unique<torch::autograd::profiler::RecordProfile>(o.profile + "." + m + ".json");
#else
    std::unique_ptr<int> prof;
    NE_CHECK(o.profile.empty(), ConfigError, "--profile: this LibTorch has no legacy RecordProfile");
#endif
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < steps; ++i) step();
    sync();
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / steps;
    prof.reset();
    BenchResult res{m, 1000 * s, batch / s, 2 * macs * flop_factor * batch / s / 1e9, peak_rss_mb()};
    results.push_back(res);
  };
  if (mode != "train") {
    model->eval();
    timed("infer", [&] {
      torch::InferenceMode g;
      model->forward(x);
    }, 1.0);
  }
  if (mode != "infer") {
    model->train();
    set_recompute(o.recompute);  // training only: evaluation never recomputes
    torch::optim::SGD opt(model->parameters(), torch::optim::SGDOptions(0.01).momentum(0.9).nesterov(true).weight_decay(4e-4));
    timed("train", [&] {
      opt.zero_grad();
      auto loss = torch::nn::functional::cross_entropy(model->forward(x), labels);
      if (o.backward)
        o.backward(loss, model->parameters());
      else
        loss.backward();
      opt.step();
    }, 3.0);
  }
  set_recompute(false);
  rep.precision = precision;
  rep.recompute = o.recompute;
  if (o.measure_mm) {
    rep.mm_gflops_per_s = mm_gflops_per_s(precision, device);
    for (auto& res : results) res.mm_fraction = res.gflops_per_s / rep.mm_gflops_per_s;
  }
  rep.macs_per_sample = macs;
  rep.threads = torch::get_num_threads();
  rep.device = device.str();
  rep.topo = topo_product_path();
  return rep;
}

}  // namespace ne::models
