#include <torch/torch.h>

#include "train/pipeline/pseudo_labels.h"

#include <cmath>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "models/autocast.h"
#include "train/engine/device.h"
#include "train/engine/loaders.h"
#include "train/engine/progress.h"
#include "train/engine/shard_scoring.h"
#include "train/methods/moe.h"

namespace ne::train {

std::vector<std::int64_t> pseudo_labels(const std::vector<float>& probs, std::int64_t C,
                                        const std::vector<std::int64_t>& given, const std::vector<std::int64_t>& clean,
                                        double threshold, bool refurbish) {
  const auto N = static_cast<std::int64_t>(given.size());
  NE_CHECK(C > 0 && static_cast<std::int64_t>(probs.size()) == N * C, Error,
           "pseudo_labels: {} scores for {} samples x {} classes", probs.size(), N, C);
  NE_CHECK(threshold >= 0 && threshold <= 1, ConfigError, "semi.threshold must be in [0, 1], got {}", threshold);
  std::vector<std::int64_t> out(N, kNoPseudoLabel);
  std::vector<char> kept(N, 0);
  for (auto i : clean) {
    NE_CHECK(i >= 0 && i < N, Error, "pseudo_labels: clean position {} outside the split of {}", i, N);
    kept[i] = 1;
  }
  for (std::int64_t i = 0; i < N; ++i) {
    if (kept[i]) out[i] = given[i];
    if (kept[i] && !refurbish) continue;
    const float* p = probs.data() + i * C;
    std::int64_t top = 0;
    for (std::int64_t c = 1; c < C; ++c)
      if (p[c] > p[top]) top = c;
    NE_CHECK(std::isfinite(p[top]), DataError, "pseudo_labels: sample {} has a non-finite score", i);
    if (p[top] >= static_cast<float>(threshold)) out[i] = top;  // in the scores' precision
  }
  return out;
}

PseudoTraining pseudo_training(const std::vector<std::int64_t>& pseudo, const std::vector<std::int64_t>& given) {
  NE_CHECK(pseudo.size() == given.size(), Error, "pseudo_training: {} pseudo-labels for {} samples", pseudo.size(),
           given.size());
  PseudoTraining t;
  t.labels = given;
  for (std::size_t i = 0; i < pseudo.size(); ++i) {
    if (pseudo[i] == kNoPseudoLabel) continue;
    t.labels[i] = pseudo[i];
    t.positions.push_back(static_cast<std::int64_t>(i));
  }
  return t;
}

nlohmann::json pseudo_report(const std::vector<std::int64_t>& pseudo, const std::vector<std::int64_t>& given,
                             const std::vector<std::int64_t>& truth, const std::vector<std::int64_t>& clean,
                             double threshold) {
  const auto N = pseudo.size();
  NE_CHECK(given.size() == N && truth.size() == N, Error, "pseudo_report: {} / {} / {} rows", N, given.size(), truth.size());
  std::vector<char> kept(N, 0);
  for (auto i : clean) kept.at(i) = 1;
  struct Part {
    std::int64_t size = 0, right = 0;
    nlohmann::json json() const {
      return {{"size", size}, {"label_precision", size ? double(right) / size : 0.0}};
    }
  } c, p, left;
  std::int64_t flipped = 0, refurbished = 0, right_now = 0, right_before = 0;
  for (std::size_t i = 0; i < N; ++i) {
    if (kept[i]) {
      ++c.size;
      c.right += pseudo[i] == truth[i];
      if (pseudo[i] != given[i]) {
        ++refurbished;
        right_now += pseudo[i] == truth[i];
        right_before += given[i] == truth[i];
      }
    } else if (pseudo[i] != kNoPseudoLabel) {
      ++p.size;
      p.right += pseudo[i] == truth[i];
      flipped += pseudo[i] != given[i];
    } else {
      ++left.size;
      left.right += given[i] == truth[i];  // the given labels of the samples left out
    }
  }
  return {{"threshold", threshold}, {"samples", N}, {"clean", c.json()}, {"pseudo", p.json()},
          {"left_out", left.json()}, {"flipped", flipped},
          {"refurbished", {{"size", refurbished}, {"right_now", right_now}, {"right_before", right_before}}},
          {"trained", {{"size", c.size + p.size},
                       {"label_precision", c.size + p.size ? double(c.right + p.right) / (c.size + p.size) : 0.0}}}};
}

namespace {

// (N, C) softmax of the MoE's fused output on every training sample, in split order.
std::vector<float> score_moe(const TrainConfig& cfg, models::MoE& moe, const data::Dataset& ds,
                             const std::vector<std::int64_t>& given, const torch::Device& device, const ProcessContext& proc) {
  std::vector<data::Modality> mods;
  for (const auto& n : moe->names) mods.push_back(nlohmann::json(n).get<data::Modality>());
  const auto& split = ds.split("train");
  auto lo = loader_options(cfg, false, mods);  // eval: no augmentation, centre crop, every sample
  data::Loader loader(split, ds.meta().layout, lo, given);
  const std::int64_t N = split.size(), C = ds.meta().num_classes;
  Parallel& par = *proc.parallel;
  Progress prog("[pseudo] scoring", (loader.batches_per_epoch() + par.world_size() - 1 - par.rank()) / par.world_size());
  std::int64_t done = 0, seen = 0;
  const auto all = score_all(par, loader, [&](const data::Batch& b) {
    std::vector<torch::Tensor> xs;
    for (const auto& x : b.x) xs.push_back(x.to(device));
    auto p = torch::softmax(moe->forward(xs).logits.to(torch::kFloat32), 1).to(torch::kCPU).to(torch::kDouble);
    seen += b.index.size(0);
    prog.update(++done, seen, "");
    return torch::cat({b.index.to(torch::kDouble).unsqueeze(1), p}, 1);
  }, 1 + C);
  prog.finish(fmt::format("{} samples", all.size(0)));
  NE_CHECK(all.size(0) == N, Error, "pseudo-labels: scored {} of {} training samples", all.size(0), N);
  std::vector<float> probs(N * C, 0.f);
  auto a = all.accessor<double, 2>();
  for (std::int64_t r = 0; r < N; ++r) {
    const auto i = static_cast<std::int64_t>(a[r][0]);
    for (std::int64_t c = 0; c < C; ++c) probs[i * C + c] = static_cast<float>(a[r][1 + c]);
  }
  return probs;
}

}  // namespace

nlohmann::json make_pseudo_labels(const TrainConfig& cfg, const std::filesystem::path& moe_path,
                                  const std::vector<std::int64_t>& clean, double threshold, bool refurbish,
                                  const std::filesystem::path& out_dir, const ProcessContext& proc) {
  const auto device = parse_device(cfg.device);
  models::apply_precision(cfg.precision_value(), device);
  data::Dataset ds(cfg.dataset);
  const auto& split = ds.split("train");
  const auto given = training_labels(ds, cfg.labels);
  auto moe = load_moe(moe_path, device);
  moe->eval();
  torch::NoGradGuard ng;
  const auto probs = score_moe(cfg, moe, ds, given, device, proc);
  const auto pseudo = pseudo_labels(probs, ds.meta().num_classes, given, clean, threshold, refurbish);
  auto report = pseudo_report(pseudo, given, split.labels(), clean, threshold);
  report["refurbish"] = refurbish;
  report["moe"] = moe_path.string();
  if (proc.writes()) {
    fs::ensure_dir(out_dir);
    npy::save(out_dir / "pseudo_labels.npy", pseudo);
    json::write_file(out_dir / "pseudo_report.json", report);
  }
  proc.parallel->barrier();
  NE_LOG_INFO("[pseudo] {} clean ({} relabelled) + {} pseudo-labelled of {} rejected (threshold {}; pseudo-label "
              "precision {:.3f}) -> {}",
              report["clean"]["size"].get<std::int64_t>(), report["refurbished"]["size"].get<std::int64_t>(),
              report["pseudo"]["size"].get<std::int64_t>(),
              report["pseudo"]["size"].get<std::int64_t>() + report["left_out"]["size"].get<std::int64_t>(), threshold,
              report["pseudo"]["label_precision"].get<double>(), (out_dir / "pseudo_labels.npy").string());
  return report;
}

}  // namespace ne::train
