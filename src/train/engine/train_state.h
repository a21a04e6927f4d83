#pragma once
// The resumable state of a run (state.pt): every network, the method's optimisers and
// per-sample state, the loop position, the partial epoch's sums and the observers' state.
// Written atomically (a unique temporary name, then rename); refused on resume when the
// configuration differs in anything that changes the numbers.
#include <filesystem>

#include <nlohmann/json.hpp>

#include "train/config.h"
#include "train/engine/method.h"

namespace ne::train {

// Sums over the steps of the epoch in progress.
struct EpochSums {
  double loss = 0;
  std::int64_t samples = 0, correct = 0, steps = 0;
  std::int64_t skipped = 0;  // batches skipped by --nan-policy skip-batch (not in steps/samples)
  double seconds = 0;
  void add(const StepStats& s);
  nlohmann::json to_json() const;
  static EpochSums from_json(const nlohmann::json& j);
};

struct LoopState {
  int epoch = 0;                // epoch in progress (or next to start)
  std::int64_t next_batch = 0;  // first batch of `epoch` still to run
  EpochSums sums;
  nlohmann::json observers = nlohmann::json::object();  // observer name -> its state
  nlohmann::json loss_scaler;                           // fp16: LossScaler::state(); null: none
};

// The configuration without the keys that do not change the numbers (paths, threads, logging).
nlohmann::json resumable_config(const TrainConfig& c);
// Whether a state saved with `saved` (its resumable_config) resumes under cfg: equal once `saved` is
// completed with today's defaults (a key TrainConfig gained since, at its default, does not block
// the resume of an older run's state; another value or an unknown key does).
bool resumes_with(const nlohmann::json& saved, const TrainConfig& cfg);

// processes: how many processes run the job (a state written mid-epoch resumes with as many)
void save_state(const std::filesystem::path& run_dir, Method& m, const LoopState& st, const TrainConfig& cfg,
                int processes);
LoopState load_state(const std::filesystem::path& run_dir, Method& m, const TrainConfig& cfg, int processes);

}  // namespace ne::train
