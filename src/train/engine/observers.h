#pragma once
// The default outputs of a run, as Trainer observers:
//   BestCheckpoints  best validation accuracy per network -> net{k}_best.pt (and the test-best
//                    epoch when report_test_best)
//   MetricsFile      metrics.jsonl, rewritten atomically every epoch
//   EpochLog         the progress bar / periodic lines, the epoch summary line and log.txt
//   ExpertExport     after the last epoch: test evaluation of every network at its last and
//                    best-validation epoch, expert.pt, test_scores.npy, val_scores.npy,
//                    confusion.csv and result.json's fields
// and, for a label-free method (Method::label_free: pretraining), instead of BestCheckpoints and
// ExpertExport:
//   EncoderExport    after the last epoch: encoder.pt (the backbone without its head) and the last
//                    epoch's readout in result.json
#include <memory>
#include <vector>

#include "train/engine/observer.h"
#include "train/engine/progress.h"

namespace ne::train {

class BestCheckpoints : public TrainObserver {
 public:
  std::string name() const override { return "best"; }
  void on_start(const TrainContext& ctx, int first_epoch) override;
  void on_epoch_end(const TrainContext& ctx, const EpochReport& r) override;
  nlohmann::json save() const override;
  void load(const nlohmann::json& j) override;

  std::vector<double> best_val;
  std::vector<int> best_epoch;
  double best_test = -1;
  int best_test_epoch = -1;
  std::vector<double> final_val;  // the last finished epoch's validation accuracies
};

class MetricsFile : public TrainObserver {
 public:
  void on_start(const TrainContext& ctx, int first_epoch) override;
  void on_epoch_end(const TrainContext& ctx, const EpochReport& r) override;

 private:
  std::vector<nlohmann::json> lines_;
};

class EpochLog : public TrainObserver {
 public:
  void on_epoch_start(const TrainContext& ctx, int epoch) override;
  void on_step(const TrainContext& ctx, const StepReport& s) override;
  void on_epoch_end(const TrainContext& ctx, const EpochReport& r) override;

 private:
  std::unique_ptr<Progress> prog_;
};

class ExpertExport : public TrainObserver {
 public:
  explicit ExpertExport(std::shared_ptr<const BestCheckpoints> best) : best_(std::move(best)) {}
  void on_finish(const TrainContext& ctx, nlohmann::json& result) override;

 private:
  std::shared_ptr<const BestCheckpoints> best_;
};

class EncoderExport : public TrainObserver {
 public:
  std::string name() const override { return "encoder"; }
  void on_epoch_end(const TrainContext& ctx, const EpochReport& r) override;
  void on_finish(const TrainContext& ctx, nlohmann::json& result) override;
  nlohmann::json save() const override { return last_; }
  void load(const nlohmann::json& j) override { last_ = j; }

 private:
  nlohmann::json last_ = nlohmann::json::object();  // the last epoch's metrics line
};

std::vector<std::shared_ptr<TrainObserver>> default_observers();
// MetricsFile, EpochLog, EncoderExport.
std::vector<std::shared_ptr<TrainObserver>> label_free_observers();

}  // namespace ne::train
