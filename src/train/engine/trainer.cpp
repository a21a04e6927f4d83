#include <torch/torch.h>

#include "train/engine/trainer.h"

#include <chrono>
#include <thread>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/rng.h"
#include "common/signal.h"
#include "models/autocast.h"
#include "models/recompute.h"
#include "train/engine/device.h"
#include "train/engine/epoch_plan.h"
#include "train/engine/evaluator.h"
#include "train/engine/loaders.h"
#include "train/engine/observers.h"
#include "train/engine/run_lock.h"
#include "train/engine/train_state.h"
#include "train/engine/val_split.h"

namespace ne::train {

// Everything one run holds between on_start and on_finish.
struct Trainer::Run {
  ProcessContext proc;
  Parallel* par = nullptr;  // proc.parallel
  torch::Device device = torch::kCPU;
  std::unique_ptr<data::Dataset> ds;
  std::filesystem::path dir;
  ValSplit vs;
  std::vector<std::int64_t> labels, train_idx;
  std::vector<std::int64_t> val_labels;  // the hold-out's: setup's split_labels, else labels
  std::vector<data::Modality> modalities;
  std::unique_ptr<Method> method;
  std::shared_ptr<LossScaler> scaler;  // precision fp16: the dynamic loss scale (loss_scaler.h)
  std::unique_ptr<EpochPlanner> planner;
  std::unique_ptr<data::Loader> train_loader, val_loader, test_loader;
  std::unique_ptr<TrainContext> ctx;
  std::vector<std::shared_ptr<TrainObserver>> observers;
  LoopState st;
  std::unique_ptr<RunLock> lock;
  template <class F>
  void notify(F&& f) {
    for (auto& o : observers) f(*o);
  }
};

Trainer::Trainer(const TrainConfig& cfg, const RunOptions& ro, TrainSetup setup)
    : cfg_(cfg), ro_(ro), setup_(std::move(setup)) {}

Trainer::~Trainer() = default;

void Trainer::add_observer(std::shared_ptr<TrainObserver> o) { extra_.push_back(std::move(o)); }

namespace {

void warn_unused_steps(const TrainConfig& cfg) {
  if (cfg.schedule.kind != ScheduleKind::step) return;
  for (int step : cfg.schedule.steps)
    if (step >= cfg.epochs)
      NE_LOG_WARN("[train] {}: schedule step {} never fires within {} epochs (the learning rate does not decay there)",
                  cfg.name, step, cfg.epochs);
}

// --parallel-nets: whether a pair of networks gets a thread each (ConfigError for "on" where the
// numbers would not be reproducible).
bool use_parallel_nets(const TrainConfig& cfg, const torch::Device& device, const Parallel& par) {
  if (cfg.parallel_nets == ParallelNets::off) return false;
  // dropout draws from the one global generator (in an order two threads would make random);
  // multi-process jobs: collectives (synchronised BatchNorm) must come in one order
  const bool reproducible = cfg.model.dropout == 0 && !par.multi();
  if (cfg.parallel_nets == ParallelNets::on) {
    NE_CHECK(reproducible, ConfigError, "--parallel-nets on: not with model.dropout > 0 (the two threads' draws "
             "would come in a random order) nor inside a multi-process job; use auto or off");
    return true;
  }
  const unsigned cores = std::thread::hardware_concurrency();
  return reproducible && device.is_cpu() && cores > 0 && 2 * torch::get_num_threads() <= static_cast<int>(cores);
}

// The training positions: the validation hold-out removed, restricted to `subset`, repeated.
std::vector<std::int64_t> training_positions(const ValSplit& vs, const std::vector<std::int64_t>& subset,
                                             std::int64_t split_size) {
  if (subset.empty()) return vs.train;
  std::vector<char> in(split_size, 0);
  for (auto i : subset) in.at(i) = 1;
  std::vector<std::int64_t> out;
  for (auto i : vs.train)
    if (in[i]) out.push_back(i);
  return out;
}

}  // namespace

void Trainer::prepare(Run& r) {
  const auto& cfg = cfg_;
  cfg.validate();
  r.proc = ro_.process();
  r.par = r.proc.parallel.get();
  if (cfg.threads > 0) torch::set_num_threads(cfg.threads);  // the config's "threads" (0: the CLI's choice)
  warn_unused_steps(cfg);
  r.device = parse_device(cfg.device);
  if (models::apply_precision(cfg.precision_value(), r.device) != Precision::fp32)
    NE_LOG_INFO("[train] {}: forward passes in {} (autocast; weights, losses and checkpoints fp32)", cfg.name,
                precision_name(cfg.precision_value()));
  models::set_recompute(cfg.recompute.value_or(false));  // --recompute (models/recompute.h)
  if (cfg.recompute.value_or(false))
    NE_LOG_INFO("[train] {}: activations recomputed per unit in the backward pass (--recompute)", cfg.name);
  r.ds = std::make_unique<data::Dataset>(cfg.dataset);
  r.labels = !setup_.train_labels.empty() ? setup_.train_labels : training_labels(*r.ds, cfg.labels);
  open_run_dir(r);
  r.modalities = setup_.modalities.empty() ? std::vector<data::Modality>{cfg.modality} : setup_.modalities;
  r.val_labels = !setup_.split_labels.empty() ? setup_.split_labels : r.labels;
  NE_CHECK(r.val_labels.size() == r.labels.size(), ConfigError, "{}: {} split labels for {} training labels", cfg.name,
           r.val_labels.size(), r.labels.size());
  r.vs = make_val_split(r.val_labels, r.ds->meta().num_classes, cfg.val_fraction, cfg.seed);
  r.train_idx = training_positions(r.vs, setup_.subset, r.ds->split("train").size());
  NE_CHECK(static_cast<int>(r.train_idx.size()) >= cfg.batch_size, ConfigError,
           "only {} training samples for batch size {}", r.train_idx.size(), cfg.batch_size);
  build_method(r);
  make_loaders(r);
  r.ctx.reset(new TrainContext{cfg, r.dir, *r.ds, r.ds->split("train"), *r.method, r.val_loader.get(),
                               *r.test_loader, r.ds->meta().num_classes, r.train_loader->batches_per_epoch(),
                               r.train_idx, r.labels, r.modalities, r.proc, *r.planner});
  add_observers(r);
  resume(r);
  log_start(r);
  r.notify([&](TrainObserver& o) { o.on_start(*r.ctx, r.st.epoch); });
}

void Trainer::open_run_dir(Run& r) {
  r.dir = std::filesystem::path(cfg_.out) / cfg_.name;
  if (!ro_.resume && !ro_.overwrite && std::filesystem::exists(r.dir / "state.pt"))
    throw ConfigError(fmt::format("run directory {} already holds a run: use --resume to continue it or --overwrite "
                                  "to start over",
                                  r.dir.string()));
  fs::ensure_dir(r.dir);
  // multi-process jobs: rank 0 holds the lock and writes every output (ProcessContext::writes());
  // every rank reads the same state.pt on resume
  if (!r.proc.writes()) return;
  r.lock = std::make_unique<RunLock>(r.dir);  // before anything in the directory is written
  json::write_file(r.dir / "config.json", cfg_.to_json());
}

void Trainer::build_method(Run& r) {
  const auto& cfg = cfg_;
  NE_CHECK(setup_.factory, Error, "Trainer: no method factory (methods/factory.h's make_method makes the config's)");
  r.method = setup_.factory(cfg, *r.ds, r.device);
  r.method->set_skip_non_finite(cfg.nan_policy == NanPolicy::skip_batch);
  r.method->set_parallel(r.proc.parallel);
  if (cfg.precision_value() == Precision::fp16) {  // CUDA only (TrainConfig's check)
    r.scaler = std::make_shared<LossScaler>();
    r.method->set_loss_scaler(r.scaler);
    NE_LOG_INFO("[train] {}: fp16 with a dynamic loss scale (initial {}, x0.5 on an overflow, x2 after {} good steps)",
                cfg.name, r.scaler->scale(), LossScaler::Options{}.growth_interval);
  }
  if (use_parallel_nets(cfg, r.device, *r.par) && r.method->set_parallel_nets(true))
    NE_LOG_INFO("[train] {}: the networks run side by side on two threads, {} intra-op thread(s) each "
                "(--parallel-nets; the same numbers as one after the other)", cfg.name, torch::get_num_threads());
  r.par->share_networks(*r.method);  // every process starts from rank 0's networks
  const double tau = r.method->uses_noise_rate() ? initial_noise_rate(cfg, *r.ds) : 0.0;
  r.planner = std::make_unique<EpochPlanner>(cfg, r.par->lr_scale(), tau);
}

void Trainer::make_loaders(Run& r) {
  const auto& cfg = cfg_;
  const auto& meta = r.ds->meta();
  const auto& train_split = r.ds->split("train");
  auto topt = loader_options(cfg, true, r.modalities);
  topt.subset = repeated(r.train_idx, cfg.data.repeat);
  topt.shard_rank = r.par->rank();  // this process's share of every epoch (one shard without a job)
  topt.shard_count = r.par->world_size();
  topt.coords = meta.coord_channels();  // a 2-D pose's score channel is not rotated
  r.method->adjust_train_loader(topt);
  r.train_loader = std::make_unique<data::Loader>(train_split, meta.layout, topt, r.labels);
  if (!r.vs.val.empty()) {
    auto vopt = loader_options(cfg, false, r.modalities);
    vopt.subset = r.vs.val;
    r.val_loader = std::make_unique<data::Loader>(train_split, meta.layout, vopt, r.val_labels);
  }
  r.test_loader =
      std::make_unique<data::Loader>(r.ds->split("test"), meta.layout, loader_options(cfg, false, r.modalities));
}

void Trainer::add_observers(Run& r) {
  if (setup_.default_outputs) r.observers = r.method->label_free() ? label_free_observers() : default_observers();
  for (auto& o : r.method->observers()) r.observers.push_back(o);  // what the method needs (a noise-rate estimate)
  r.observers.insert(r.observers.end(), extra_.begin(), extra_.end());
  r.observers.insert(r.observers.end(), ro_.observers.begin(), ro_.observers.end());
}

void Trainer::resume(Run& r) {
  if (!ro_.resume || !std::filesystem::exists(r.dir / "state.pt")) return;
  r.st = load_state(r.dir, *r.method, cfg_, r.par->world_size());
  if (r.scaler && !r.st.loss_scaler.is_null()) r.scaler->load(r.st.loss_scaler);
  r.notify([&](TrainObserver& o) {
    if (!o.name().empty() && r.st.observers.contains(o.name())) o.load(r.st.observers.at(o.name()));
  });
  // mid-epoch: state.pt holds the partial epoch's sums over every process; rank 0 carries them
  if (r.st.next_batch > 0) r.par->keep_on_writer(r.st.sums, *r.method);
  NE_LOG_INFO("[train] resuming {} at epoch {} batch {}", r.dir.string(), r.st.epoch + 1, r.st.next_batch);
}

void Trainer::log_start(const Run& r) const {
  const auto& cfg = cfg_;
  NE_LOG_INFO("[train] {}: method {} backbone {} modality {}, {} train / {} val / {} test samples, {} batches/epoch, "
              "{} epochs, device {}, {} threads",
              cfg.name, r.method->name(), models::backbone_name(cfg.model.backbone), data::modality_name(cfg.modality),
              r.train_idx.size(), r.vs.val.size(), r.ds->split("test").size(), r.ctx->batches_per_epoch, cfg.epochs,
              cfg.device, torch::get_num_threads());
  const int W = r.par->world_size();
  if (r.par->multi())
    NE_LOG_INFO("[train] {}: {} processes, batch {} per process = global batch {}, {} batches/epoch per process, "
                "BatchNorm {}", r.par->describe(), W, cfg.batch_size, cfg.batch_size * W, r.ctx->batches_per_epoch,
                r.par->sync_bn() ? "synchronised" : "per process");
  if (r.par->lr_scale() != 1.0)
    NE_LOG_INFO("[train] --scale-lr: learning rate x{} ({} -> {})", r.par->lr_scale(), cfg.optim.lr,
                cfg.optim.lr * r.par->lr_scale());
}

TrainOutcome Trainer::run() {
  const auto& cfg = cfg_;
  Run r;
  prepare(r);
  TrainOutcome outcome;
  outcome.run_dir = r.dir;
  install_interrupt_handler();
  for (; r.st.epoch < cfg.epochs; ++r.st.epoch) {
    const int e = r.st.epoch;
    if (!train_epoch(r, e)) {
      outcome.interrupted = true;
      return outcome;
    }
    auto report = evaluate_epoch(r, e);
    r.notify([&](TrainObserver& o) { o.on_epoch_end(*r.ctx, report); });
    r.st.epoch = e + 1;
    r.st.next_batch = 0;
    r.st.sums = EpochSums{};
    checkpoint(r);
    r.par->barrier();  // rank 0's files of this epoch exist before any rank goes on
    r.st.epoch = e;  // the for-increment moves to e + 1
    if (r.par->any(interrupted())) {
      outcome.interrupted = true;
      return outcome;
    }
  }
  r.method->set_train(false);
  nlohmann::json result = {{"name", cfg.name}, {"method", r.method->name()}, {"modality", cfg.modality},
                           {"backbone", cfg.model.backbone}, {"epochs", cfg.epochs}};
  r.notify([&](TrainObserver& o) { o.on_finish(*r.ctx, result); });
  if (r.proc.writes()) json::write_file(r.dir / "result.json", result);
  r.par->barrier();
  outcome.result = result;
  return outcome;
}

bool Trainer::train_epoch(Run& r, int e) {
  const auto nb = r.ctx->batches_per_epoch;
  if (r.st.next_batch == 0) r.method->reset_epoch_stats();
  r.method->set_train(true);
  if (r.scaler && r.st.next_batch == 0) r.scaler->begin_epoch();  // mid-epoch: the count resumed
  r.train_loader->start_epoch(e, r.st.next_batch);
  r.notify([&](TrainObserver& o) { o.on_epoch_start(*r.ctx, e); });
  // after on_epoch_start: a noise-rate estimate made there is this epoch's tau
  r.method->begin_epoch(r.planner->at(e));
  const auto t0 = std::chrono::steady_clock::now();
  const double secs_before = r.st.sums.seconds;
  auto elapsed = [&] { return secs_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  while (auto b = r.train_loader->next()) {
    if (r.planner->per_iteration()) r.method->set_lr(r.planner->lr_within(e, double(b->batch_index) / nb));
    train_step(r, e, *b);
    const auto& sm = r.st.sums;
    const auto n = std::max<std::int64_t>(1, sm.samples);
    const StepReport sr{e, sm.steps, sm.samples, sm.loss / n, double(sm.correct) / n};
    r.notify([&](TrainObserver& o) { o.on_step(*r.ctx, sr); });
    if (step_checkpoint(r, e, elapsed())) return false;
  }
  r.st.sums.seconds = elapsed();
  r.par->end_epoch(r.st.sums, *r.method);  // the epoch's sums over every process (the global batch)
  NE_CHECK(r.st.sums.steps > 0 || r.st.sums.skipped == 0, Error,
           "epoch {}: every batch ({}) had a non-finite loss or gradient and was skipped; stopped with the last good "
           "checkpoint {} kept", e + 1, r.st.sums.skipped, (r.dir / "state.pt").string());
  return true;
}

void Trainer::train_step(Run& r, int e, data::Batch& b) {
  const auto& cfg = cfg_;
  // dropout and any sampling inside a step: a function of (seed, epoch, batch), so resume is exact
  // (and of the process: rank 0, as a single process, keeps the plain stream)
  const auto step_seed = derive_seed(cfg.seed, (static_cast<std::uint64_t>(e) << 32) + b.batch_index);
  torch::manual_seed(r.par->step_seed(step_seed));
  r.notify([&](TrainObserver& o) { o.before_step(*r.ctx, e, b); });
  auto s = r.method->train_step(b, e);
  if (s.skipped && cfg.nan_policy == NanPolicy::skip_batch) {
    ++r.st.sums.skipped;
    NE_LOG_WARN("[train] epoch {} step {}: the loss or a gradient is not finite ({}); batch skipped, no weight "
                "changed (--nan-policy skip-batch; {} skipped this epoch)", e + 1, b.batch_index, s.loss,
                r.st.sums.skipped);
  } else {
    NE_CHECK(std::isfinite(s.loss) && !s.skipped, Error,
             "epoch {} step {}: the loss is not finite ({}); stopped with the last good checkpoint {} kept (lower "
             "the learning rate, check the input; --nan-policy skip-batch skips such batches)",
             e + 1, b.batch_index, s.loss, (r.dir / "state.pt").string());
    r.st.sums.add(s);
  }
  r.st.next_batch = b.batch_index + 1;
}

bool Trainer::step_checkpoint(Run& r, int e, double seconds) {
  const auto nb = r.ctx->batches_per_epoch;
  const bool periodic = cfg_.checkpoint_every_steps > 0 && r.st.next_batch % cfg_.checkpoint_every_steps == 0 &&
                        r.st.next_batch < nb;
  const bool stop_now = r.par->any(interrupted());  // a signal to any process stops every process at the same step
  if (!periodic && !stop_now) return false;
  r.st.sums.seconds = seconds;
  // a multi-process job: rank 0 saves the partial epoch's sums over every process, and from here on
  // holds them while the others count afresh, so the epoch's final reduction (and a resume from
  // this checkpoint) counts every step once
  r.par->reduce(r.st.sums, *r.method);
  checkpoint(r);
  r.par->keep_on_writer(r.st.sums, *r.method);
  r.par->barrier();
  if (stop_now)
    NE_LOG_INFO("[train] interrupted at epoch {} batch {}: checkpoint written to {}; continue with --resume", e + 1,
                r.st.next_batch, (r.dir / "state.pt").string());
  return stop_now;
}

EpochReport Trainer::evaluate_epoch(Run& r, int e) {
  const auto& cfg = cfg_;
  const auto& sm = r.st.sums;
  r.method->set_train(false);
  EpochReport rep;
  rep.epoch = e;
  rep.line = {{"epoch", e}, {"lr", r.planner->at(e).lr}, {"train_loss", sm.loss / std::max<std::int64_t>(1, sm.samples)},
              {"train_acc", double(sm.correct) / std::max<std::int64_t>(1, sm.samples)},
              {"samples_per_s", sm.samples / std::max(1e-9, sm.seconds)}, {"epoch_s", sm.seconds}};
  if (sm.skipped > 0) rep.line["skipped_batches"] = sm.skipped;
  if (r.scaler) rep.line.update({{"loss_scale", r.scaler->scale()}, {"overflow_steps", r.scaler->overflow_steps()}});
  const auto info = r.method->epoch_info(e);
  for (auto it = info.begin(); it != info.end(); ++it) rep.line[it.key()] = it.value();
  const int nets = r.method->num_nets();
  if (r.method->label_free()) {  // no classifier: the method's own readout (e.g. kNN top-1 of the embedding)
    rep.line.update(r.method->readout(*r.ctx, e));
    rep.val_acc.assign(nets, 0.0);
    return rep;
  }
  // validation per network against the noisy labels (what a user has); true-label accuracy as a diagnostic
  std::vector<double> val_true(nets, 0.0);
  rep.val_acc.assign(nets, 0.0);
  const auto& truth = r.ctx->train_split.labels();
  for (int k = 0; k < nets; ++k) {
    auto predict = [&](const data::Batch& b) { return r.method->predict(b, k); };
    if (r.val_loader) {
      auto v = evaluate(*r.proc.parallel, *r.val_loader, predict, r.ctx->num_classes, false);
      rep.val_acc[k] = v.top1;
      std::vector<std::int64_t> t;
      auto idx = v.index.accessor<std::int64_t, 1>();
      for (std::int64_t i = 0; i < v.index.size(0); ++i) t.push_back(truth[idx[i]]);
      val_true[k] = score_tensor_metrics(v.scores, torch::tensor(t, torch::kLong), r.ctx->num_classes).top1;
    }
    if (cfg.report_test_best) rep.test_acc.push_back(evaluate(*r.proc.parallel, *r.test_loader, predict, r.ctx->num_classes, true).top1);
  }
  rep.line["val_acc"] = rep.val_acc;
  rep.line["val_acc_true_labels"] = val_true;
  if (cfg.report_test_best) rep.line["test_acc"] = rep.test_acc;
  return rep;
}

void Trainer::checkpoint(Run& r) {
  r.notify([&](TrainObserver& o) {
    if (!o.name().empty()) r.st.observers[o.name()] = o.save();
  });
  if (r.scaler) r.st.loss_scaler = r.scaler->state();
  if (r.proc.writes()) save_state(r.dir, *r.method, r.st, cfg_, r.par->world_size());
}

}  // namespace ne::train
