#pragma once
// NPC end to end on a trained classifier (post-hoc; the classifier is never updated):
// predictions yhat and penultimate features on the training split, the KNN prior, the
// generative model trained by the Trainer (NpcMethod: same resume, atomic checkpoints and outputs
// as every method) for `epochs`, the calibrated prediction on the test split.
//
// Output folder (a Trainer run directory, see engine/trainer.h) plus:
//   npc_config.json   the resolved options
//   npc_model.pt      the generative model (feature extractor + encoder + decoder) = expert.pt
//   test_scores.npy   log p(y|x) of the calibrated posterior (N x K, test-split order;
//                     softmax of a row gives back the posterior)
//   result.json       top1/top5/per_class of the calibrated prediction ("npc", "best_val", "last"),
//                     the classifier's own ("classifier"), and the prior's training accuracy
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "train/config.h"
#include "train/engine/trainer.h"

namespace ne::train {

struct NpcConfig {
  TrainConfig base;          // dataset, modality, data/augmentation options, seed, device, batch sizes
  std::string ckpt;          // the trained classifier
  std::filesystem::path out; // output folder
  int epochs = 10;           // total_iter
  // at least this many optimizer steps (more epochs on small datasets): the reference's 10 epochs
  // are ~3,900 steps on CIFAR; 10 epochs of a few hundred samples leave the encoder near its
  // random init, and the calibrated posterior then follows the encoder's init, not the data
  std::int64_t min_steps = 1000;
  double lr = 1e-3;          // Adam
  double prior_norm = 5.0;   // rho
  double beta = 1.0;         // KL weight
  int knn = 10;              // neighbours
  void validate() const;     // throws ConfigError
  // the knobs a run config's "baselines.npc" section sets (common/config_fields.h)
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("epochs", s.epochs), v("min_steps", s.min_steps), v("lr", s.lr), v("prior_norm", s.prior_norm), v("beta", s.beta),
        v("knn", s.knn);
  }
  nlohmann::json to_json() const;
};

// A config whose data options follow the classifier's training run when <ckpt dir>/config.json
// exists (window, feeder, crop), else the defaults.
TrainConfig npc_base_config(const std::string& ckpt);

nlohmann::json run_npc(const NpcConfig& cfg, const RunOptions& ro = {});

}  // namespace ne::train
