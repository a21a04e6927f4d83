#pragma once
// The typed training configuration, parsed once from JSON (strict: unknown keys are errors) and
// overridden by command-line flags. The fully resolved config is written to the run directory.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::train {

struct OptimConfig {
  std::string name = "sgd";  // sgd (momentum, nesterov) | adam
  double lr = 0.1;
  double momentum = 0.9;
  bool nesterov = true;
  double weight_decay = 4e-4;
  double beta1 = 0.9, beta2 = 0.999;
};

// Learning-rate plans of the references:
//   step    (CTR-GCN) epoch e < warmup: lr*(e+1)/warmup; then lr * gamma^(#steps <= e)
//   cosine  (HD-GCN)  linear warm-up per epoch, then cosine per iteration to lr*min_factor
//   coteach (Co-teaching / NoiseEraSAR) constant until decay_start*epochs, then linear to 0,
//           and Adam's beta1 switches from 0.9 to 0.1 at the decay start
struct ScheduleConfig {
  std::string kind = "step";
  int warmup_epochs = 5;
  std::vector<int> steps = {35, 55};
  double gamma = 0.1;
  double decay_start = 0.6;
  double min_factor = 1e-3;
};

struct DataConfig {
  std::string feeder = "ntu";  // ntu (CTR-GCN NTU feeder) | ucla (CTR-GCN NW-UCLA feeder)
  int window = 64;
  double p_min = 0.5, p_max = 1.0, test_p = 0.95;
  int min_crop = 64;
  bool random_rot = true;
  double rot_theta = 0.3;
  int repeat = 1;              // visits of each training sample per epoch (NW-UCLA recipe: 5)
  bool shuffle = true;         // shuffle the training order each epoch (the official MoE loader: false)
  int prefetch = 2;
};

struct MethodConfig {
  std::string name = "ce";     // ce | coteach | sop
  double forget_rate = -1;     // co-teaching tau; < 0 = the label file's noise ratio
  int num_gradual = 10;        // T_k
  int warmup_epochs = 0;       // co-teaching: epochs on every sample (forget rate 0) before the ramp
  double exponent = 1.0;       // c
  // SOP (issue 6)
  double lr_u = 1.0, lr_v = 10.0, sop_balance = 0.0, sop_consistency = 0.0;
};

struct ModelConfig {
  std::string backbone = "ctrgcn";
  int base_channels = 64;
  double dropout = 0.0;
  int hdgcn_com = 0;
};

struct TrainConfig {
  std::string name = "train";
  std::string dataset;          // dataset folder
  std::string labels;           // noisy label name (labels/<name>.npy); empty = clean labels
  std::string modality = "joint";
  std::string out = "runs";     // runs directory; the run lives in <out>/<name>
  int epochs = 65;
  int batch_size = 64;
  int test_batch_size = 64;
  double val_fraction = 0.05;   // held out from the (noisy) training data for model selection
  std::uint64_t seed = 1;
  std::string device = "cpu";
  int threads = 0;
  bool report_test_best = false;  // evaluate test every epoch and report the test-best epoch
  int checkpoint_every_steps = 0; // mid-epoch checkpoints (0 = once per epoch)
  int log_every_steps = 0;        // plain progress lines when not on a TTY (0 = ~10 per epoch)
  // Which weights become expert.pt / test_scores.npy: the best-validation epoch of the network with
  // the best validation accuracy, or the last epoch of the network with the best final validation
  // accuracy (more robust when the noisy validation split is tiny).
  std::string expert_checkpoint = "best-val";  // best-val | last
  OptimConfig optim;
  ScheduleConfig schedule;
  DataConfig data;
  MethodConfig method;
  ModelConfig model;

  void validate() const;  // throws ConfigError
  nlohmann::json to_json() const;
  // Applies the keys present in j onto *this (unknown keys are ConfigErrors naming them).
  void merge_json(const nlohmann::json& j, const std::string& what);
};

}  // namespace ne::train
