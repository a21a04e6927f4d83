#include <torch/torch.h>

#include "cli/eval_knn.h"

#include <iostream>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "train/engine/loaders.h"
#include "train/pretrain/encoder_eval.h"
#include "train/select/knn_agreement.h"

namespace ne::cli {

void add_knn_eval_flags(cxxopts::Options& opts) {
  opts.add_options("knn")("knn", "kNN top-1 of the checkpoint's embedding (encoder.pt or a classifier's pooled "
                                 "features) on the test split against the training split's labels")(
      "knn-k", "--knn: neighbours (cosine similarity, votes weighted by exp(similarity / 0.1))",
      cxxopts::value<int>()->default_value("20"))(
      "agreement-out", "--knn: also write each training sample's kNN label agreement (the share of its k nearest "
      "training neighbours carrying its given label; .npy, rows = training split order) and print the kNN "
      "noise-rate estimate", cxxopts::value<std::string>())(
      "embedding-out", "--knn: also write the training split's embedding (.npy float32, N x D, rows = training "
      "split order; un-augmented, as the kNN search sees it) for analysis outside the tool",
      cxxopts::value<std::string>());
}

int run_knn_eval(const cxxopts::ParseResult& r, train::TrainConfig cfg) {
  const auto ckpt = r["ckpt"].as<std::string>();
  const int k = r["knn-k"].as<int>();
  NE_CHECK(k >= 1, ConfigError, "--knn-k must be >= 1, got {}", k);
  data::Dataset ds(cfg.dataset);
  models::Classifier net;
  const auto features = train::encoder_features(ckpt, ds, cfg, !r.count("modality"), net);
  const auto given = train::training_labels(ds, cfg.labels);
  // the training split's embedding once: the readout's bank, the agreement, --embedding-out
  const auto emb = train::split_embedding(features, ds, "train", cfg);
  const auto res = train::knn_readout(emb, given, ds.split("train").labels(), train::split_embedding(features, ds, "test", cfg),
                                      ds.split("test").labels(), k, ds.meta().num_classes, !cfg.labels.empty());
  std::cout << fmt::format("kNN top-1 of {} (modality {}), k = {}, cosine, weighted vote: {} test samples against {} "
                           "training samples\n", ckpt, data::modality_name(cfg.modality), res.k, res.queries, res.bank);
  std::cout << fmt::format("  {:<38} {:6.2f}%\n", cfg.labels.empty() ? "training labels (clean)" :
                           "given labels (" + cfg.labels + ")", 100 * res.top1_given);
  if (res.noisy) std::cout << fmt::format("  {:<38} {:6.2f}%\n", "true training labels", 100 * res.top1_true);
  auto j = res.to_json();
  j["ckpt"] = ckpt;
  j["labels"] = cfg.labels;
  j["modality"] = data::modality_name(cfg.modality);
  if (r.count("agreement-out")) {
    const std::filesystem::path out = r["agreement-out"].as<std::string>();
    const auto a = train::knn_agreement_of(emb, ds, cfg, given, k);
    train::write_knn_agreement(out, a.agreement);
    std::cout << fmt::format("  kNN label agreement of the {} training samples -> {}\n", a.agreement.size(), out.string());
    std::cout << fmt::format("  noise-rate estimate of the given labels: {:.3f} [{:.3f}, {:.3f}] ({})\n",
                             a.cooccurrence.value, a.cooccurrence.low, a.cooccurrence.high, a.cooccurrence.method);
    std::cout << fmt::format("  Dawid-Skene estimate (for comparison): {:.3f} [{:.3f}, {:.3f}]\n", a.noise_rate.value,
                             a.noise_rate.low, a.noise_rate.high);
    std::cout << fmt::format("  deconvolution median rule (for comparison): {:.3f}\n", a.deconvolution);
    j["agreement"] = {{"file", out.string()}, {"noise_rate", a.noise_rate.to_json()},
                      {"cooccurrence", a.cooccurrence.to_json()}, {"deconvolution", a.deconvolution}};
  }
  if (r.count("embedding-out")) {
    const std::filesystem::path out = r["embedding-out"].as<std::string>();
    const auto e = emb.to(torch::kFloat).contiguous();
    npy::save(out, {e.size(0), e.size(1)}, e.data_ptr<float>());
    std::cout << fmt::format("  embedding of the {} training samples ({} dims) -> {}\n", e.size(0), e.size(1),
                             out.string());
    j["embedding"] = out.string();
  }
  if (r.count("eval-out")) {
    const std::filesystem::path out = r["eval-out"].as<std::string>();
    fs::ensure_dir(out);
    json::write_file(out / "knn.json", j);
  }
  return 0;
}

}  // namespace ne::cli
