// noiseerasar ensemble --dataset DIR --scores a.npy,b.npy,c.npy [--weights 0.6,0.6,0.4]
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "common/error.h"
#include "data/dataset.h"
#include "train/pipeline/ensemble.h"

namespace ne::cli {
namespace {

int run_ensemble(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Weighted sum of softmax test scores of several streams; prints top-1/top-5");
  opts.add_options()("dataset", "dataset folder (for the test labels)", cxxopts::value<std::string>())(
      "scores", "comma-separated score files (N x K .npy, test-split order)", cxxopts::value<std::vector<std::string>>())(
      "weights", "comma-separated weights (default joint/bone/motion 0.6,0.6,0.4)", cxxopts::value<std::vector<double>>())(
      "split", "split the scores belong to", cxxopts::value<std::string>()->default_value("test"))(
      "out", "write the fused scores here (.npy)", cxxopts::value<std::string>());
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("dataset") && r.count("scores"), ConfigError, "--dataset and --scores are required");
  data::Dataset ds(r["dataset"].as<std::string>());
  const auto& sp = ds.split(r["split"].as<std::string>());
  auto files = r["scores"].as<std::vector<std::string>>();
  std::vector<double> w = r.count("weights") ? r["weights"].as<std::vector<double>>() : std::vector<double>{0.6, 0.6, 0.4};
  if (!r.count("weights")) w.resize(files.size(), 0.4);
  std::vector<torch::Tensor> scores;
  for (auto& f : files) scores.push_back(train::load_scores(f, sp.size(), ds.meta().num_classes));
  auto fused = train::ensemble_scores(scores, w);
  auto res = train::score_tensor_metrics(fused, torch::tensor(sp.labels(), torch::kLong), ds.meta().num_classes);
  if (r.count("out")) train::write_scores(r["out"].as<std::string>(), fused);
  std::cout << fmt::format("ensemble of {} streams: top-1 {:.2f}%  top-5 {:.2f}%\n", files.size(), 100 * res.top1,
                           100 * res.top5);
  return 0;
}

NE_COMMAND("ensemble", "weighted softmax ensemble of score files", run_ensemble);

}  // namespace
}  // namespace ne::cli
