#include <torch/torch.h>

#include "train/engine/trainer.h"

#include <chrono>
#include <csignal>
#include <limits>
#include <thread>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "common/signal.h"
#include "dist/world.h"
#include "models/autocast.h"
#include "train/engine/device.h"
#include "train/engine/evaluator.h"
#include "train/engine/loaders.h"
#include "train/engine/lr_schedule.h"
#include "train/engine/observers.h"
#include "train/engine/noise_rate_observer.h"
#include "train/engine/run_lock.h"
#include "train/engine/train_state.h"
#include "train/engine/val_split.h"
#include "train/methods/factory.h"

namespace ne::train {

// Everything one run holds between on_start and on_finish.
struct Trainer::Run {
  torch::Device device = torch::kCPU;
  std::unique_ptr<data::Dataset> ds;
  std::filesystem::path dir;
  ValSplit vs;
  std::vector<std::int64_t> labels, train_idx;
  std::vector<data::Modality> modalities;
  std::unique_ptr<Method> method;
  std::unique_ptr<data::Loader> train_loader, val_loader, test_loader;
  std::unique_ptr<TrainContext> ctx;
  std::vector<std::shared_ptr<TrainObserver>> observers;
  LoopState st;
  std::int64_t steps_this_process = 0;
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
bool use_parallel_nets(const TrainConfig& cfg, const torch::Device& device) {
  if (cfg.parallel_nets == ParallelNets::off) return false;
  // dropout draws from the one global generator (in an order two threads would make random);
  // multi-process jobs: collectives (synchronised BatchNorm) must come in one order
  const bool reproducible = cfg.model.dropout == 0 && !dist::active();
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

// The networks' parameters and/or buffers, in a fixed order (the same on every process).
std::vector<torch::Tensor> net_tensors(Method& m, bool params, bool buffers) {
  std::vector<torch::Tensor> out;
  for (int k = 0; k < m.num_nets(); ++k) {
    if (params)
      for (auto& p : m.net_module(k).parameters()) out.push_back(p);
    if (buffers)
      for (auto& b : m.net_module(k).buffers()) out.push_back(b);
  }
  return out;
}

// In place on every process: the partial epoch's sums (steps and skipped batches summed, not per
// process) and the method's epoch statistics, over every process.
void reduce_partial_epoch(EpochSums& sm, Method& m) {
  auto t = torch::tensor({sm.loss, double(sm.samples), double(sm.correct), double(sm.steps), double(sm.skipped)},
                         torch::kDouble);
  dist::allreduce_sum(t);
  sm.loss = t[0].item<double>();
  sm.samples = static_cast<std::int64_t>(t[1].item<double>());
  sm.correct = static_cast<std::int64_t>(t[2].item<double>());
  sm.steps = static_cast<std::int64_t>(t[3].item<double>());
  sm.skipped = static_cast<std::int64_t>(t[4].item<double>());
  m.reduce_epoch_stats();
}

// A process other than rank 0 after a reduction: rank 0 holds the sums so far (the elapsed
// seconds stay: they are per process).
void clear_partial_epoch(EpochSums& sm, Method& m) {
  const double secs = sm.seconds;
  sm = EpochSums{};
  sm.seconds = secs;
  m.reset_epoch_stats();
}

}  // namespace

void Trainer::prepare(Run& r) {
  const auto& cfg = cfg_;
  cfg.validate();
  if (cfg.threads > 0) torch::set_num_threads(cfg.threads);  // the config's "threads" (0: the CLI's choice)
  warn_unused_steps(cfg);
  r.device = parse_device(cfg.device);
  NE_CHECK(cfg.precision_value() != Precision::fp16, ConfigError,
           "precision fp16: training needs a loss scaler, which is not implemented; use bf16 (inference: eval, predict, "
           "bench --mode infer take fp16 on CUDA)");
  if (models::apply_precision(cfg.precision_value(), r.device) != Precision::fp32)
    NE_LOG_INFO("[train] {}: forward passes in {} (autocast; weights, losses and checkpoints fp32)", cfg.name,
                precision_name(cfg.precision_value()));
  r.ds = std::make_unique<data::Dataset>(cfg.dataset);
  const auto& meta = r.ds->meta();
  const auto& train_split = r.ds->split("train");
  r.labels = !setup_.train_labels.empty() ? setup_.train_labels : training_labels(*r.ds, cfg.labels);
  r.dir = std::filesystem::path(cfg.out) / cfg.name;
  if (!ro_.resume && !ro_.overwrite && std::filesystem::exists(r.dir / "state.pt"))
    throw ConfigError(fmt::format("run directory {} already holds a run: use --resume to continue it or --overwrite "
                                  "to start over",
                                  r.dir.string()));
  fs::ensure_dir(r.dir);
  // multi-process jobs: rank 0 holds the lock and writes every output (fs::output_suppressed on
  // the others); every rank reads the same state.pt on resume
  if (dist::is_writer()) r.lock = std::make_unique<RunLock>(r.dir);  // before anything in the directory is written
  json::write_file(r.dir / "config.json", cfg.to_json());

  r.modalities = setup_.modalities.empty() ? std::vector<data::Modality>{cfg.modality} : setup_.modalities;
  const auto& modalities = r.modalities;
  r.vs = make_val_split(r.labels, meta.num_classes, cfg.val_fraction, cfg.seed);
  r.train_idx = training_positions(r.vs, setup_.subset, train_split.size());
  NE_CHECK(static_cast<int>(r.train_idx.size()) >= cfg.batch_size, ConfigError,
           "only {} training samples for batch size {}", r.train_idx.size(), cfg.batch_size);

  r.method = (setup_.factory ? setup_.factory : MethodFactory(make_method))(cfg, *r.ds, r.device);
  r.method->set_skip_non_finite(cfg.nan_policy == NanPolicy::skip_batch);
  if (use_parallel_nets(cfg, r.device) && r.method->set_parallel_nets(true))
    NE_LOG_INFO("[train] {}: the networks run side by side on two threads, {} intra-op thread(s) each "
                "(--parallel-nets; the same numbers as one after the other)", cfg.name, torch::get_num_threads());
  if (dist::active()) dist::broadcast(net_tensors(*r.method, true, true));  // every process starts from rank 0's networks
  auto topt = loader_options(cfg, true, modalities);
  topt.subset = repeated(r.train_idx, cfg.data.repeat);
  topt.shard_rank = dist::rank();  // this process's share of every epoch (one shard without a job)
  topt.shard_count = dist::world_size();
  topt.coords = meta.coord_channels();  // a 2-D pose's score channel is not rotated
  r.method->adjust_train_loader(topt);
  r.train_loader = std::make_unique<data::Loader>(train_split, meta.layout, topt, r.labels);
  if (!r.vs.val.empty()) {
    auto vopt = loader_options(cfg, false, modalities);
    vopt.subset = r.vs.val;
    r.val_loader = std::make_unique<data::Loader>(train_split, meta.layout, vopt, r.labels);
  }
  r.test_loader = std::make_unique<data::Loader>(r.ds->split("test"), meta.layout, loader_options(cfg, false, modalities));
  r.ctx.reset(new TrainContext{cfg, r.dir, *r.ds, train_split, *r.method, r.val_loader.get(), *r.test_loader,
                               meta.num_classes, r.train_loader->batches_per_epoch(), r.train_idx, r.labels,
                               r.modalities});

  if (setup_.default_outputs) r.observers = r.method->label_free() ? label_free_observers() : default_observers();
  // method.forget_rate "auto": the noise rate estimated after the warm-up, for methods that use one
  if (cfg.method.forget_rate.is_auto() && r.method->uses_noise_rate())
    r.observers.push_back(std::make_shared<NoiseRateObserver>());
  r.observers.insert(r.observers.end(), extra_.begin(), extra_.end());
  if (ro_.resume && std::filesystem::exists(r.dir / "state.pt")) {
    r.st = load_state(r.dir, *r.method, cfg);
    r.notify([&](TrainObserver& o) {
      if (!o.name().empty() && r.st.observers.contains(o.name())) o.load(r.st.observers.at(o.name()));
    });
    // mid-epoch: state.pt holds the partial epoch's sums over every process; rank 0 carries them
    if (dist::rank() > 0 && r.st.next_batch > 0) clear_partial_epoch(r.st.sums, *r.method);
    NE_LOG_INFO("[train] resuming {} at epoch {} batch {}", r.dir.string(), r.st.epoch + 1, r.st.next_batch);
  }
  NE_LOG_INFO("[train] {}: method {} backbone {} modality {}, {} train / {} val / {} test samples, {} batches/epoch, "
              "{} epochs, device {}, {} threads",
              cfg.name, r.method->name(), models::backbone_name(cfg.model.backbone), data::modality_name(cfg.modality), r.train_idx.size(), r.vs.val.size(),
              r.ds->split("test").size(), r.ctx->batches_per_epoch, cfg.epochs, cfg.device, torch::get_num_threads());
  if (dist::active())
    NE_LOG_INFO("[train] {}: {} processes, batch {} per process = global batch {}, {} batches/epoch per process, "
                "BatchNorm {}", dist::describe(), dist::world_size(), cfg.batch_size, cfg.batch_size * dist::world_size(),
                r.ctx->batches_per_epoch, dist::sync_bn() ? "synchronised" : "per process");
  if (dist::lr_scale() != 1.0)
    NE_LOG_INFO("[train] --scale-lr: learning rate x{} ({} -> {})", dist::lr_scale(), cfg.optim.lr,
                cfg.optim.lr * dist::lr_scale());
  r.notify([&](TrainObserver& o) { o.on_start(*r.ctx, r.st.epoch); });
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
    dist::barrier();  // rank 0's files of this epoch exist before any rank goes on
    r.st.epoch = e;  // the for-increment moves to e + 1
    if (dist::active() ? dist::any(interrupted()) : interrupted()) {
      outcome.interrupted = true;
      return outcome;
    }
  }
  r.method->set_train(false);
  nlohmann::json result = {{"name", cfg.name}, {"method", r.method->name()}, {"modality", cfg.modality},
                           {"backbone", cfg.model.backbone}, {"epochs", cfg.epochs}};
  r.notify([&](TrainObserver& o) { o.on_finish(*r.ctx, result); });
  json::write_file(r.dir / "result.json", result);
  if (!ro_.rank_weights_dir.empty()) {  // testing: bypasses the rank > 0 write suppression on purpose
    std::vector<torch::Tensor> all;
    for (auto& t : net_tensors(*r.method, true, true)) all.push_back(t.detach().cpu());
    fs::ensure_dir(ro_.rank_weights_dir);
    torch::save(all, (ro_.rank_weights_dir / fmt::format("rank{}.pt", dist::rank())).string());
  }
  dist::barrier();
  outcome.result = result;
  return outcome;
}

bool Trainer::train_epoch(Run& r, int e) {
  const auto& cfg = cfg_;
  const auto lr = lr_at(cfg.optim, cfg.schedule, cfg.epochs, e);
  const auto nb = r.ctx->batches_per_epoch;
  const double scale = dist::lr_scale();  // --scale-lr: the rate times the number of processes
  r.method->begin_epoch(e, lr.lr * scale, lr.beta1);
  if (r.st.next_batch == 0) r.method->reset_epoch_stats();
  r.method->set_train(true);
  r.train_loader->start_epoch(e, r.st.next_batch);
  r.notify([&](TrainObserver& o) { o.on_epoch_start(*r.ctx, e); });
  const auto t0 = std::chrono::steady_clock::now();
  const double secs_before = r.st.sums.seconds;
  auto elapsed = [&] { return secs_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  while (auto b = r.train_loader->next()) {
    if (per_iteration(cfg.schedule)) r.method->set_lr(scale * lr_at(cfg.optim, cfg.schedule, cfg.epochs, e, double(b->batch_index) / nb).lr);
    // dropout and any sampling inside a step: a function of (seed, epoch, batch), so resume is exact
    // (and of the process: rank 0, as a single process, keeps the plain stream)
    const auto step_seed = derive_seed(cfg.seed, (static_cast<std::uint64_t>(e) << 32) + b->batch_index);
    torch::manual_seed(dist::rank() == 0 ? step_seed : derive_seed(step_seed, static_cast<std::uint64_t>(dist::rank())));
    if (ro_.nan_at_step >= 0 && e * nb + b->batch_index == ro_.nan_at_step) {
      b->x.at(0) = b->x.at(0).clone();
      b->x.at(0).view(-1)[0] = std::numeric_limits<float>::quiet_NaN();
    }
    auto s = r.method->train_step(*b, e);
    if (s.skipped && cfg.nan_policy == NanPolicy::skip_batch) {
      ++r.st.sums.skipped;
      NE_LOG_WARN("[train] epoch {} step {}: the loss or a gradient is not finite ({}); batch skipped, no weight "
                  "changed (--nan-policy skip-batch; {} skipped this epoch)", e + 1, b->batch_index, s.loss, r.st.sums.skipped);
    } else {
      NE_CHECK(std::isfinite(s.loss) && !s.skipped, Error,
               "epoch {} step {}: the loss is not finite ({}); stopped with the last good checkpoint {} kept (lower "
               "the learning rate, check the input; --nan-policy skip-batch skips such batches)",
               e + 1, b->batch_index, s.loss, (r.dir / "state.pt").string());
      r.st.sums.add(s);
    }
    r.st.next_batch = b->batch_index + 1;
    if (ro_.abort_after_steps > 0 && ++r.steps_this_process >= ro_.abort_after_steps) std::raise(SIGKILL);
    const auto& sm = r.st.sums;
    const auto n = std::max<std::int64_t>(1, sm.samples);
    const StepReport sr{e, sm.steps, sm.samples, sm.loss / n, double(sm.correct) / n};
    r.notify([&](TrainObserver& o) { o.on_step(*r.ctx, sr); });
    const bool periodic = cfg.checkpoint_every_steps > 0 && r.st.next_batch % cfg.checkpoint_every_steps == 0 &&
                          r.st.next_batch < nb;
    // a signal to any process stops every process at the same step
    const bool stop_now = dist::active() ? dist::any(interrupted()) : interrupted();
    if (periodic || stop_now) {
      r.st.sums.seconds = elapsed();
      // a multi-process job: rank 0 saves the partial epoch's sums over every process, and from
      // here on holds them while the others count afresh, so the epoch's final reduction (and a
      // resume from this checkpoint) counts every step once
      if (dist::active()) reduce_partial_epoch(r.st.sums, *r.method);
      checkpoint(r);
      if (dist::active() && dist::rank() > 0) clear_partial_epoch(r.st.sums, *r.method);
      dist::barrier();
      if (stop_now) {
        NE_LOG_INFO("[train] interrupted at epoch {} batch {}: checkpoint written to {}; continue with --resume", e + 1,
                    r.st.next_batch, (r.dir / "state.pt").string());
        return false;
      }
    }
  }
  r.st.sums.seconds = elapsed();
  if (dist::active()) {  // the epoch's sums over every process (the metrics describe the global batch)
    reduce_partial_epoch(r.st.sums, *r.method);
    r.st.sums.steps /= dist::world_size();  // steps per process
    r.st.sums.skipped /= dist::world_size();
    // per-process BatchNorm: rank 0's running statistics for everyone (as DDP)
    if (!dist::sync_bn()) dist::broadcast(net_tensors(*r.method, false, true));
  }
  NE_CHECK(r.st.sums.steps > 0 || r.st.sums.skipped == 0, Error,
           "epoch {}: every batch ({}) had a non-finite loss or gradient and was skipped; stopped with the last good "
           "checkpoint {} kept", e + 1, r.st.sums.skipped, (r.dir / "state.pt").string());
  return true;
}

EpochReport Trainer::evaluate_epoch(Run& r, int e) {
  const auto& cfg = cfg_;
  const auto& sm = r.st.sums;
  const auto lr = lr_at(cfg.optim, cfg.schedule, cfg.epochs, e);
  r.method->set_train(false);
  EpochReport rep;
  rep.epoch = e;
  rep.line = {{"epoch", e}, {"lr", lr.lr * dist::lr_scale()}, {"train_loss", sm.loss / std::max<std::int64_t>(1, sm.samples)},
              {"train_acc", double(sm.correct) / std::max<std::int64_t>(1, sm.samples)},
              {"samples_per_s", sm.samples / std::max(1e-9, sm.seconds)}, {"epoch_s", sm.seconds}};
  if (sm.skipped > 0) rep.line["skipped_batches"] = sm.skipped;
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
      auto v = evaluate(*r.val_loader, predict, r.ctx->num_classes, false);
      rep.val_acc[k] = v.top1;
      std::vector<std::int64_t> t;
      auto idx = v.index.accessor<std::int64_t, 1>();
      for (std::int64_t i = 0; i < v.index.size(0); ++i) t.push_back(truth[idx[i]]);
      val_true[k] = score_tensor_metrics(v.scores, torch::tensor(t, torch::kLong), r.ctx->num_classes).top1;
    }
    if (cfg.report_test_best) rep.test_acc.push_back(evaluate(*r.test_loader, predict, r.ctx->num_classes, true).top1);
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
  save_state(r.dir, *r.method, r.st, cfg_);
}

TrainOutcome run_training(const TrainConfig& cfg, const RunOptions& ro) { return Trainer(cfg, ro).run(); }

}  // namespace ne::train
