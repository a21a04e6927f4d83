// noiseerasar predict --ckpt CKPT --input x.npy --out scores.npy [--probs]: eval-mode logits
// (or softmax probabilities) (N, K) for a float32 array (N, C, T, V, M).
#include <torch/torch.h>

#include "cli/command.h"
#include "common/error.h"
#include "common/log.h"
#include "common/npy.h"
#include "models/autocast.h"
#include "models/checkpoint_io.h"

namespace ne::cli {
namespace {

int run_predict(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Run a model on an (N, C, T, V, M) float32 .npy array");
  opts.add_options()("ckpt", "noiseerasar checkpoint", cxxopts::value<std::string>())(
      "input", "float32 .npy of shape (N, C, T, V, M)", cxxopts::value<std::string>())(
      "out", "float32 .npy (N, K) to write", cxxopts::value<std::string>())(
      "probs", "write softmax probabilities instead of logits")(
      "batch", "samples per forward pass", cxxopts::value<int>()->default_value("32"))(
      "precision", "fp32 | bf16 (autocast; fp32 on a CPU without bf16 instructions, with a warning)",
      cxxopts::value<std::string>()->default_value("fp32"));
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("ckpt") && r.count("input") && r.count("out"), ConfigError, "--ckpt, --input and --out are required");
  const int batch = r["batch"].as<int>();
  NE_CHECK(batch >= 1, ConfigError, "--batch must be >= 1");
  models::apply_precision(parse_precision(r["precision"].as<std::string>()), torch::kCPU);
  auto [spec, model] = models::load_classifier(r["ckpt"].as<std::string>(), torch::kCPU);
  const std::string in = r["input"].as<std::string>();
  std::vector<int64_t> shape;
  auto data = npy::load<float>(in, &shape);
  NE_CHECK(shape.size() == 5, DataError, "{}: expected shape (N, C, T, V, M), got {} dimensions", in, shape.size());
  NE_CHECK(shape[1] == spec.in_channels && shape[3] == spec.layout.num_joints && shape[4] == spec.persons, DataError,
           "{}: shape ({}, {}, {}, {}, {}) does not fit the model (C={}, V={}, M={})", in, shape[0], shape[1], shape[2],
           shape[3], shape[4], spec.in_channels, spec.layout.num_joints, spec.persons);
  auto x = torch::from_blob(data.data(), shape, torch::kFloat32);
  model->eval();
  torch::InferenceMode guard;
  std::vector<torch::Tensor> outs;
  for (int64_t b = 0; b < shape[0]; b += batch) {
    auto y = model->forward(x.slice(0, b, std::min<int64_t>(shape[0], b + batch)));
    outs.push_back(r.count("probs") ? torch::softmax(y, 1) : y);
  }
  auto y = shape[0] ? torch::cat(outs).contiguous() : torch::zeros({0, spec.num_classes});
  npy::save<float>(r["out"].as<std::string>(), {y.size(0), y.size(1)}, y.data_ptr<float>());
  NE_LOG_INFO("[predict] {} samples -> {}", shape[0], r["out"].as<std::string>());
  return 0;
}

NE_COMMAND("predict", "run a checkpoint on an (N, C, T, V, M) .npy array, write (N, K) scores", run_predict);

}  // namespace
}  // namespace ne::cli
