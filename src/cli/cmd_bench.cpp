// noiseerasar bench --backbone NAME [--batch B --frames T --persons M --threads N --device D
// --steps S]: times eval forward (inference mode) and full training steps (forward, backward,
// SGD-nesterov) after warm-up; prints a table, or one JSON object per measurement with --json.
#include <torch/torch.h>
#if __has_include(<torch/csrc/autograd/profiler_legacy.h>)
#include <torch/csrc/autograd/profiler_legacy.h>
#define NE_HAVE_RECORD_PROFILE 1
#endif

#include <sys/resource.h>

#include <chrono>
#include <iostream>

#include "cli/command.h"
#include "cli/model_options.h"
#include "common/allocator.h"
#include "common/error.h"
#include "models/factory.h"
#include "models/topo_product.h"

namespace ne::cli {
namespace {

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

struct Result {
  std::string mode;
  double ms_per_step = 0, samples_per_s = 0, gflops_per_s = 0, rss = 0;
};

int run_bench(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Benchmark a backbone: inference and training throughput");
  opts.add_options()("batch", "batch size", cxxopts::value<int>()->default_value("16"))(
      "frames", "window T", cxxopts::value<int>()->default_value("64"))(
      "device", "cpu | cuda", cxxopts::value<std::string>()->default_value("cpu"))(
      "steps", "timed steps per mode", cxxopts::value<int>()->default_value("5"))(
      "warmup", "untimed steps per mode", cxxopts::value<int>()->default_value("2"))(
      "mode", "infer | train | both", cxxopts::value<std::string>()->default_value("both"))(
      "malloc", "glibc allocator: default | tuned (no mmap/trim for large blocks)",
      cxxopts::value<std::string>()->default_value("tuned"))(
      "json", "one JSON object per line per measurement")(
      "profile", "write a per-operator trace of the timed steps (chrome://tracing JSON) to this file",
      cxxopts::value<std::string>());
  add_model_options(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  auto spec = model_spec_from(r);
  const int batch = r["batch"].as<int>(), frames = r["frames"].as<int>(), steps = r["steps"].as<int>(),
            warmup = r["warmup"].as<int>();
  NE_CHECK(batch >= 1 && frames >= 4 && steps >= 1 && warmup >= 0, ConfigError,
           "--batch >= 1, --frames >= 4, --steps >= 1, --warmup >= 0 required");
  const std::string mode = r["mode"].as<std::string>(), malloc_mode = r["malloc"].as<std::string>();
  NE_CHECK(mode == "infer" || mode == "train" || mode == "both", ConfigError, "--mode must be infer, train or both");
  NE_CHECK(malloc_mode == "default" || malloc_mode == "tuned", ConfigError, "--malloc must be default or tuned");
  if (malloc_mode == "tuned") {
    // Keep freed activation buffers in the heap instead of returning them to the kernel, so the
    // next step does not page-fault them in again.
    apply_tuned_malloc();
  }
  torch::Device device(r["device"].as<std::string>());
  NE_CHECK(!device.is_cuda() || torch::cuda::is_available(), ConfigError, "--device cuda: no CUDA device in this build");
  auto model = models::make_classifier(spec);
  const double macs = static_cast<double>(models::macs_per_sample(*model, spec, frames));
  model->to(device);
  auto x = torch::randn({batch, spec.in_channels, frames, spec.layout.num_joints, spec.persons}, torch::TensorOptions().device(device));
  auto labels = torch::randint(spec.num_classes, {batch}, torch::TensorOptions().dtype(torch::kLong).device(device));
  auto sync = [&] {
    if (device.is_cuda()) torch::cuda::synchronize();
  };
  std::vector<Result> results;
  auto timed = [&](const std::string& m, const std::function<void()>& step, double flop_factor) {
    for (int i = 0; i < warmup; ++i) step();
    sync();
#ifdef NE_HAVE_RECORD_PROFILE
    std::unique_ptr<torch::autograd::profiler::RecordProfile> prof;
    if (r.count("profile")) prof = std::make_unique<torch::autograd::profiler::RecordProfile>(
                                r["profile"].as<std::string>() + "." + m + ".json");
#else
    std::unique_ptr<int> prof;
    NE_CHECK(!r.count("profile"), ConfigError, "--profile: this LibTorch has no legacy RecordProfile");
#endif
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < steps; ++i) step();
    sync();
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / steps;
    prof.reset();
    Result res{m, 1000 * s, batch / s, 2 * macs * flop_factor * batch / s / 1e9, peak_rss_mb()};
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
    torch::optim::SGD opt(model->parameters(), torch::optim::SGDOptions(0.01).momentum(0.9).nesterov(true).weight_decay(4e-4));
    timed("train", [&] {
      opt.zero_grad();
      torch::nn::functional::cross_entropy(model->forward(x), labels).backward();
      opt.step();
    }, 3.0);
  }
  const int threads = torch::get_num_threads();
  const std::string topo_path = models::topo_product_path();
  if (r.count("json")) {
    for (auto& res : results) {
      nlohmann::json j = {{"backbone", spec.backbone}, {"mode", res.mode},   {"batch", batch},
                          {"frames", frames},          {"persons", spec.persons}, {"threads", threads},
                          {"device", device.str()},    {"samples_per_s", res.samples_per_s},
                          {"ms_per_step", res.ms_per_step}, {"gflops_per_s", res.gflops_per_s},
                          {"peak_rss_mb", res.rss},    {"width", spec.base_channels},
                          {"macs_per_sample", macs},   {"malloc", malloc_mode}, {"steps", steps},
                          {"topo", topo_path}};
      j["peak_cuda_mb"] = nullptr;  // not exposed by this LibTorch build's C++ API
      std::cout << j.dump() << std::endl;
    }
    return 0;
  }
  std::cout << fmt::format(
      "{} width {} | batch {} | T {} | M {} | {} threads | {} | {:.3f} GMAC/sample | malloc {} | topology {}\n",
      spec.backbone, spec.base_channels, batch, frames, spec.persons, threads, device.str(), macs / 1e9, malloc_mode,
      topo_path);
  std::cout << fmt::format("{:<6} {:>12} {:>12} {:>10} {:>12}\n", "mode", "samples/s", "ms/step", "GFLOP/s", "peak RSS MB");
  for (auto& res : results)
    std::cout << fmt::format("{:<6} {:>12.2f} {:>12.1f} {:>10.1f} {:>12.0f}\n", res.mode, res.samples_per_s, res.ms_per_step,
                             res.gflops_per_s, res.rss);
  return 0;
}

NE_COMMAND("bench", "time a backbone's inference and training steps (table or --json)", run_bench);

}  // namespace
}  // namespace ne::cli
