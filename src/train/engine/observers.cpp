#include <torch/torch.h>

#include "train/engine/observers.h"

#include <fstream>

#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "train/engine/evaluator.h"

namespace ne::train {

// ---- BestCheckpoints

void BestCheckpoints::on_start(const TrainContext& ctx, int) {
  const auto nets = static_cast<std::size_t>(ctx.method.num_nets());
  if (best_val.size() != nets) best_val.assign(nets, -1.0), best_epoch.assign(nets, -1);
}

void BestCheckpoints::on_epoch_end(const TrainContext& ctx, const EpochReport& r) {
  for (int k = 0; k < ctx.method.num_nets(); ++k) {
    if (r.val_acc[k] > best_val[k] || !ctx.val_loader) {  // without a validation split: the latest epoch
      best_val[k] = r.val_acc[k];
      best_epoch[k] = r.epoch;
      if (ctx.process.writes()) ctx.method.export_net(k, ctx.run_dir / fmt::format("net{}_best.pt", k));
    }
  }
  if (!r.test_acc.empty()) {
    const double now = *std::max_element(r.test_acc.begin(), r.test_acc.end());
    if (now > best_test) best_test = now, best_test_epoch = r.epoch;
  }
  final_val = r.val_acc;
}

nlohmann::json BestCheckpoints::save() const {
  return {{"best_val", best_val}, {"best_epoch", best_epoch}, {"best_test", best_test},
          {"best_test_epoch", best_test_epoch}, {"final_val", final_val}};
}

void BestCheckpoints::load(const nlohmann::json& j) {
  best_val = j.at("best_val").get<std::vector<double>>();
  best_epoch = j.at("best_epoch").get<std::vector<int>>();
  best_test = j.at("best_test");
  best_test_epoch = j.at("best_test_epoch");
  final_val = j.at("final_val").get<std::vector<double>>();
}

// ---- MetricsFile

void MetricsFile::on_start(const TrainContext& ctx, int first_epoch) {
  // a resumed run keeps the lines of the epochs before the one it continues
  lines_.clear();
  std::ifstream in(ctx.run_dir / "metrics.jsonl");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded() && j.value("epoch", 1 << 30) < first_epoch) lines_.push_back(j);
  }
}

void MetricsFile::on_epoch_end(const TrainContext& ctx, const EpochReport& r) {
  lines_.push_back(r.line);
  std::string s;
  for (auto& l : lines_) s += l.dump() + "\n";
  if (ctx.process.writes()) fs::write_text_atomic(ctx.run_dir / "metrics.jsonl", s);
}

// ---- EpochLog

void EpochLog::on_epoch_start(const TrainContext& ctx, int epoch) {
  prog_ = std::make_unique<Progress>(fmt::format("[train] epoch {}/{}", epoch + 1, ctx.cfg.epochs), ctx.batches_per_epoch,
                                     ctx.cfg.log_every_steps);
}

void EpochLog::on_step(const TrainContext&, const StepReport& s) {
  prog_->update(s.steps, s.samples, fmt::format("loss {:.3f} acc {:.3f}", s.mean_loss, s.train_acc));
}

void EpochLog::on_epoch_end(const TrainContext& ctx, const EpochReport& r) {
  const auto& line = r.line;
  std::string msg = fmt::format("loss {:.4f} train-acc {:.3f}", line["train_loss"].get<double>(), line["train_acc"].get<double>());
  if (ctx.val_loader) {
    msg += " val-acc";
    for (double v : r.val_acc) msg += fmt::format(" {:.3f}", v);
  }
  if (line.contains("knn_test_top1")) msg += fmt::format(" knn-test-top1 {:.3f}", line["knn_test_top1"].get<double>());
  if (line.contains("kept_precision")) {
    msg += " kept-precision";
    for (double v : line["kept_precision"]) msg += fmt::format(" {:.3f}", v);
  }
  if (!r.test_acc.empty()) {
    msg += " test-acc";
    for (double v : r.test_acc) msg += fmt::format(" {:.3f}", v);
  }
  msg += fmt::format(" lr {:.2e} {:.1f} samples/s", line["lr"].get<double>(), line["samples_per_s"].get<double>());
  if (prog_) prog_->finish(msg);
  if (!ctx.process.writes()) return;
  const auto log = ctx.run_dir / "log.txt";
  std::string text = std::filesystem::exists(log) ? fs::read_text(log) : std::string();
  fs::write_text_atomic(log, text + fmt::format("epoch {}/{} {}\n", r.epoch + 1, ctx.cfg.epochs, msg));
}

// ---- ExpertExport

void ExpertExport::on_finish(const TrainContext& ctx, nlohmann::json& result) {
  auto& m = ctx.method;
  const int K = ctx.num_classes;
  const bool use_last = ctx.cfg.expert_checkpoint == ExpertCheckpoint::last || !ctx.val_loader;
  const bool writes = ctx.process.writes();  // the other processes of a job evaluate beside it
  auto score = [&](int k) { return use_last ? best_->final_val.at(k) : best_->best_val.at(k); };
  int expert = 0;
  for (int k = 1; k < m.num_nets(); ++k)
    if (score(k) > score(expert)) expert = k;
  result["nets"] = nlohmann::json::array();
  EvalResult expert_eval;
  for (int k = 0; k < m.num_nets(); ++k) {
    if (writes) m.export_net(k, ctx.run_dir / fmt::format("net{}_last.pt", k));
    auto predict = [&](const data::Batch& b) { return m.predict(b, k); };
    auto last = evaluate(*ctx.process.parallel, ctx.test_loader, predict, K, true);
    m.restore_net(k, ctx.run_dir / fmt::format("net{}_best.pt", k));
    auto best = evaluate(*ctx.process.parallel, ctx.test_loader, predict, K, true);
    result["nets"].push_back({{"net", k}, {"best_val", best_->best_val[k]}, {"best_epoch", best_->best_epoch[k]},
                              {"final_val", best_->final_val.at(k)}, {"test_last", last.to_json()},
                              {"test_best_val", best.to_json()}});
    if (k == expert) {
      expert_eval = use_last ? last : best;
      result["last"] = last.to_json();
      result["best_val"] = best.to_json();
    }
  }
  const auto chosen = ctx.run_dir / fmt::format(use_last ? "net{}_last.pt" : "net{}_best.pt", expert);
  if (writes) {
    fs::copy_atomic(chosen, ctx.run_dir / "expert.pt");
    write_scores(ctx.run_dir / "test_scores.npy", expert_eval.scores);
    // what the networks learned from: training-split rows, ascending (no validation row, no repeat)
    npy::save(ctx.run_dir / "train_index.npy", ctx.train_positions);
    write_confusion_csv(ctx.run_dir / "confusion.csv", expert_eval, ctx.ds.meta().class_names);
  }
  if (ctx.val_loader) {
    // the expert's logits on the (noisy) validation split, for choices made on validation data
    // (e.g. the ensemble weights): rows in val_index.npy order, labels = the noisy labels
    m.restore_net(expert, chosen);
    auto v = evaluate(*ctx.process.parallel, *ctx.val_loader, [&](const data::Batch& b) { return m.predict(b, expert); }, K, false);
    std::vector<std::int64_t> vi(v.index.data_ptr<std::int64_t>(), v.index.data_ptr<std::int64_t>() + v.index.numel());
    if (writes) {
      write_scores(ctx.run_dir / "val_scores.npy", v.scores);
      npy::save(ctx.run_dir / "val_index.npy", vi);
    }
  }
  result["expert_net"] = expert;
  result["expert"] = expert_eval.to_json();
  result["selected"] = use_last ? "last" : "best-val";
  result["test_scores"] = "test_scores.npy (rows = test split order, logits)";
  if (ctx.cfg.report_test_best)
    result["test_best"] = {{"top1", best_->best_test}, {"epoch", best_->best_test_epoch},
                           {"note", "model selection on the test set, for comparison with the paper only"}};
  NE_LOG_INFO("[train] {} done: test top-1 {:.4f} at the best-val epoch {} of net {}, {:.4f} at the last epoch; "
              "expert.pt = {}; outputs in {}",
              ctx.cfg.name, result["best_val"]["top1"].get<double>(), best_->best_epoch[expert] + 1, expert,
              result["last"]["top1"].get<double>(), chosen.filename().string(), ctx.run_dir.string());
}

// ---- EncoderExport

void EncoderExport::on_epoch_end(const TrainContext&, const EpochReport& r) { last_ = r.line; }

void EncoderExport::on_finish(const TrainContext& ctx, nlohmann::json& result) {
  if (ctx.process.writes()) ctx.method.export_net(0, ctx.run_dir / "encoder.pt");
  result["encoder"] = "encoder.pt";
  result["last_epoch"] = last_;
  NE_LOG_INFO("[train] {} done: encoder.pt in {}{}", ctx.cfg.name, ctx.run_dir.string(),
              last_.contains("knn_test_top1") ? fmt::format(" (kNN test top-1 {:.4f})", last_["knn_test_top1"].get<double>()) : "");
}

std::vector<std::shared_ptr<TrainObserver>> label_free_observers() {
  return {std::make_shared<MetricsFile>(), std::make_shared<EpochLog>(), std::make_shared<EncoderExport>()};
}

std::vector<std::shared_ptr<TrainObserver>> default_observers() {
  auto best = std::make_shared<BestCheckpoints>();
  return {best, std::make_shared<MetricsFile>(), std::make_shared<EpochLog>(), std::make_shared<ExpertExport>(best)};
}

}  // namespace ne::train
