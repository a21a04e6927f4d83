#include <torch/torch.h>

#include "train/select/noise_rate_observer.h"

#include "common/error.h"
#include "common/log.h"
#include "common/npy.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "train/engine/loaders.h"
#include "train/engine/shard_scoring.h"

namespace ne::train {

TrainingPredictions training_predictions(const TrainContext& ctx, const std::vector<std::int64_t>& positions) {
  auto opt = loader_options(ctx.cfg, false, ctx.modalities);
  opt.subset = positions;
  data::Loader loader(ctx.train_split, ctx.ds.meta().layout, opt, ctx.train_labels);
  const int K = ctx.num_classes;
  TrainingPredictions out;
  out.probs.assign(positions.size() * K, 0.0f);
  out.losses.assign(positions.size(), 0.0);
  for (auto p : positions) out.given.push_back(ctx.train_labels.at(p));
  const int nets = ctx.method.num_nets();
  ctx.method.set_train(false);
  // rows: the nets' mean class probabilities, their mean loss against the given label
  const auto rows = score_all(*ctx.process.parallel, loader, [&](const data::Batch& b) {
    torch::Tensor p, l;
    for (int k = 0; k < nets; ++k) {
      auto logits = ctx.method.predict(b, k).to(torch::kCPU).to(torch::kFloat);
      auto ce = torch::nn::functional::cross_entropy(logits, b.y,
                                                     torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kNone));
      auto sm = torch::softmax(logits, 1);
      p = k == 0 ? sm : p + sm;
      l = k == 0 ? ce : l + ce;
    }
    return torch::cat({(p / nets).to(torch::kDouble), (l / nets).to(torch::kDouble).unsqueeze(1)}, 1);
  }, K + 1);
  NE_CHECK(rows.size(0) == static_cast<std::int64_t>(positions.size()), Error,
           "noise-rate estimate: scored {} of {} training samples", rows.size(0), positions.size());
  const auto probs = rows.narrow(1, 0, K).to(torch::kFloat).contiguous();
  const auto losses = rows.select(1, K).contiguous();
  std::copy(probs.data_ptr<float>(), probs.data_ptr<float>() + probs.numel(), out.probs.begin());
  std::copy(losses.data_ptr<double>(), losses.data_ptr<double>() + losses.numel(), out.losses.begin());
  return out;
}

void NoiseRateObserver::on_start(const TrainContext& ctx, int) {
  if (!estimate_.is_null()) ctx.planner.set_noise_rate(estimate_.at("value").get<double>());  // resumed
}

void NoiseRateObserver::on_epoch_start(const TrainContext& ctx, int epoch) {
  if (!estimate_.is_null() || epoch < ctx.cfg.method.warmup_epochs) return;
  NE_LOG_INFO("[noise-rate] scoring {} training samples after {} warm-up epoch(s)", ctx.train_positions.size(),
              ctx.cfg.method.warmup_epochs);
  const auto tp = training_predictions(ctx, ctx.train_positions);
  if (ctx.process.writes()) {  // the losses behind the estimate, for a reader who wants to see the two groups
    std::vector<float> lf(tp.losses.begin(), tp.losses.end());
    npy::save(ctx.run_dir / "noise_rate_losses.npy", lf);
    npy::save(ctx.run_dir / "noise_rate_index.npy", ctx.train_positions);
  }
  ctx.method.set_train(true);
  const auto seed = derive_seed(ctx.cfg.seed, seed_stream::kNoiseRate);
  const auto e = estimate_noise_rate_confident(tp.probs, tp.given, ctx.num_classes, seed);
  const auto mix = estimate_noise_rate(tp.losses, seed);
  estimate_ = e.to_json();
  estimate_["epoch"] = epoch;
  estimate_["loss_mixture"] = mix.to_json();
  ctx.planner.set_noise_rate(e.value);
  NE_LOG_INFO("[noise-rate] loss-mixture estimate {:.3f} ({:.3f}-{:.3f}), reported only", mix.value, mix.low, mix.high);
  NE_LOG_INFO("[noise-rate] estimated noise rate {:.3f} (95% interval {:.3f}-{:.3f}; confident learning on {} "
              "training samples): tau = {:.3f}",
              e.value, e.low, e.high, e.samples, e.value);
}

void NoiseRateObserver::on_finish(const TrainContext&, nlohmann::json& result) {
  if (!estimate_.is_null()) result["noise_rate_estimate"] = estimate_;
}

}  // namespace ne::train
