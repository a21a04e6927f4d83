#include <torch/torch.h>

#include "cli/eval_knn.h"

#include <iostream>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "data/dataset.h"
#include "models/encoder_io.h"
#include "train/engine/device.h"
#include "train/engine/loaders.h"
#include "train/methods/factory.h"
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
      "noise-rate estimate", cxxopts::value<std::string>());
}

namespace {
// Agreement of the given labels over the whole training split, and the noise-rate estimate.
nlohmann::json write_agreement(const train::FeatureFn& features, const data::Dataset& ds, const train::TrainConfig& cfg,
                               const std::vector<std::int64_t>& given, int k, const std::filesystem::path& out) {
  const auto emb = train::split_embedding(features, ds, "train", cfg);
  const auto agreement = train::knn_label_agreement(emb, given, k);
  train::write_knn_agreement(out, agreement);
  const auto rate = train::estimate_noise_rate_knn(emb, given, ds.meta().num_classes, k,
                                                   derive_seed(cfg.seed, seed_stream::kNoiseRate));
  std::cout << fmt::format("  kNN label agreement of the {} training samples -> {}\n", agreement.size(), out.string());
  std::cout << fmt::format("  noise-rate estimate of the given labels: {:.3f} [{:.3f}, {:.3f}] ({})\n", rate.value,
                           rate.low, rate.high, rate.method);
  return {{"agreement", out.string()}, {"noise_rate", rate.to_json()}};
}
}  // namespace

int run_knn_eval(const cxxopts::ParseResult& r, train::TrainConfig cfg) {
  const auto ckpt = r["ckpt"].as<std::string>();
  const int k = r["knn-k"].as<int>();
  NE_CHECK(k >= 1, ConfigError, "--knn-k must be >= 1, got {}", k);
  data::Dataset ds(cfg.dataset);
  const auto file = models::read_backbone_file(ckpt);
  if (!r.count("modality") && !file.modality.empty()) cfg.modality = data::parse_modality(file.modality);
  auto want = train::model_spec(cfg, ds.meta(), ds.meta().channels);
  want.backbone = file.spec.backbone;
  want.base_channels = file.spec.base_channels;
  want.hdgcn_com = file.spec.hdgcn_com;
  models::check_backbone_compatible(file, want, data::modality_name(cfg.modality), "eval --knn: --ckpt");
  const auto device = train::parse_device(cfg.device);
  auto net = models::backbone_from_file(file, device);
  train::FeatureFn features = [&](const torch::Tensor& x) { return net->forward_features(x.to(device)); };
  const auto given = train::training_labels(ds, cfg.labels);
  const auto res = train::encoder_knn_readout(features, ds, cfg, {}, given, k);
  std::cout << fmt::format("kNN top-1 of {} ({} embedding, modality {}), k = {}, cosine, weighted vote: {} test "
                           "samples against {} training samples\n", ckpt, models::backbone_name(file.spec.backbone),
                           data::modality_name(cfg.modality), res.k, res.queries, res.bank);
  std::cout << fmt::format("  {:<38} {:6.2f}%\n", cfg.labels.empty() ? "training labels (clean)" :
                           "given labels (" + cfg.labels + ")", 100 * res.top1_given);
  if (res.noisy) std::cout << fmt::format("  {:<38} {:6.2f}%\n", "true training labels", 100 * res.top1_true);
  auto j = res.to_json();
  j["ckpt"] = ckpt;
  j["labels"] = cfg.labels;
  j["modality"] = data::modality_name(cfg.modality);
  if (r.count("agreement-out"))
    j["agreement"] = write_agreement(features, ds, cfg, given, k, r["agreement-out"].as<std::string>());
  if (r.count("eval-out")) {
    const std::filesystem::path out = r["eval-out"].as<std::string>();
    fs::ensure_dir(out);
    json::write_file(out / "knn.json", j);
  }
  return 0;
}

}  // namespace ne::cli
