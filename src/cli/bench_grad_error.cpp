#include "cli/bench_grad_error.h"

#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "common/error.h"
#include "common/npy.h"
#include "models/checkpoint_io.h"
#include "models/grad_error.h"

namespace ne::cli {

void add_grad_error_options(cxxopts::Options& opts) {
  opts.add_options("gradient error")(
      "grad-error", "a checkpoint: its gradients on one batch in --precision against fp32 (relative errors, all "
      "parameters and per group), instead of timing", cxxopts::value<std::string>())(
      "input", "with --grad-error: the batch, float32 .npy (N, C, T, V, M)", cxxopts::value<std::string>())(
      "labels", "with --grad-error: its labels, int64 .npy (N)", cxxopts::value<std::string>());
}

namespace {

torch::Tensor load_tensor(const std::string& path, bool labels) {
  std::vector<std::int64_t> shape;
  if (labels) {
    auto v = npy::load<std::int64_t>(path, &shape);
    NE_CHECK(shape.size() == 1, DataError, "{}: labels must be one-dimensional, got {} dimensions", path, shape.size());
    return torch::from_blob(v.data(), shape, torch::kInt64).clone();
  }
  auto v = npy::load<float>(path, &shape);
  NE_CHECK(shape.size() == 5, DataError, "{}: the batch must be (N, C, T, V, M), got {} dimensions", path, shape.size());
  auto t = torch::from_blob(v.data(), shape, torch::kFloat32).clone();
  NE_CHECK(torch::isfinite(t).all().item<bool>(), DataError, "{}: NaN or Inf in the batch", path);
  return t;
}

nlohmann::json to_json(const models::GradErrorReport& r, const std::string& ckpt) {
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& g : r.groups)
    groups.push_back({{"group", g.name}, {"tensors", g.tensors}, {"fp32_norm", g.fp32_norm}, {"rel_error", g.rel_error},
                      {"zero_gradient", g.zero}});
  return {{"checkpoint", ckpt},         {"precision", precision_name(r.precision)}, {"logits_rel_error", r.logits_rel_error},
          {"loss_fp32", r.loss_fp32},    {"loss", r.loss_p},                         {"all_rel_error", r.all_rel_error},
          {"excluded_zero_grad", r.excluded}, {"groups", groups}};
}

}  // namespace

int run_grad_error_command(const cxxopts::ParseResult& r) {
  NE_CHECK(r.count("input") && r.count("labels"), ConfigError, "--grad-error needs --input X.npy and --labels Y.npy");
  const auto ckpt = r["grad-error"].as<std::string>();
  const auto x = load_tensor(r["input"].as<std::string>(), false);
  const auto y = load_tensor(r["labels"].as<std::string>(), true);
  auto net = models::load_classifier(ckpt, torch::kCPU).second;
  const auto rep = models::grad_error(net, x, y, parse_precision(r["precision"].as<std::string>()));
  if (r.count("json")) {
    std::cout << to_json(rep, ckpt).dump() << std::endl;
    return 0;
  }
  std::cout << fmt::format("{} against fp32 on {} samples: logits {:.4f}, loss {:.5f} vs {:.5f}, gradients {:.4f} "
                           "(relative errors; {} zero-gradient tensors left out)\n",
                           precision_name(rep.precision), x.size(0), rep.logits_rel_error, rep.loss_p, rep.loss_fp32,
                           rep.all_rel_error, rep.excluded);
  std::cout << fmt::format("{:<40} {:>7} {:>12} {:>10}\n", "group", "tensors", "fp32 norm", "rel error");
  for (const auto& g : rep.groups)
    std::cout << fmt::format("{:<40} {:>7} {:>12.4g} {:>10.4f}{}\n", g.name, g.tensors, g.fp32_norm, g.rel_error,
                             g.zero ? "  (zero gradient in exact arithmetic)" : "");
  return 0;
}

}  // namespace ne::cli
