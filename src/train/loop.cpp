#include <torch/torch.h>

#include "train/loop.h"

#include <csignal>
#include <fstream>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "common/rng.h"
#include "common/signal.h"
#include "train/evaluator.h"
#include "train/lr_schedule.h"
#include "train/method_factory.h"
#include "train/progress.h"
#include "train/val_split.h"

namespace ne::train {
namespace {

constexpr int kStateVersion = 1;

struct EpochAcc {
  double loss = 0;
  std::int64_t samples = 0, correct = 0, steps = 0;
  std::vector<std::int64_t> kept, kept_clean;
  double seconds = 0;
  nlohmann::json to_json() const {
    return {{"loss", loss}, {"samples", samples}, {"correct", correct}, {"steps", steps},
            {"kept", kept}, {"kept_clean", kept_clean}, {"seconds", seconds}};
  }
  static EpochAcc from_json(const nlohmann::json& j) {
    EpochAcc a;
    a.loss = j.at("loss");
    a.samples = j.at("samples");
    a.correct = j.at("correct");
    a.steps = j.at("steps");
    a.kept = j.at("kept").get<std::vector<std::int64_t>>();
    a.kept_clean = j.at("kept_clean").get<std::vector<std::int64_t>>();
    a.seconds = j.at("seconds");
    return a;
  }
  void add(const StepStats& s) {
    loss += s.loss;
    samples += s.samples;
    correct += s.correct;
    ++steps;
    if (kept.size() < s.kept.size()) kept.resize(s.kept.size()), kept_clean.resize(s.kept.size());
    for (std::size_t k = 0; k < s.kept.size(); ++k) kept[k] += s.kept[k], kept_clean[k] += s.kept_clean[k];
  }
};

struct LoopState {
  int epoch = 0;               // epoch in progress (or next to start)
  std::int64_t next_batch = 0; // first batch of `epoch` still to run
  std::vector<double> best_val;
  std::vector<int> best_epoch;
  double best_test = -1;
  int best_test_epoch = -1;
  EpochAcc acc;
  nlohmann::json to_json() const {
    return {{"format_version", kStateVersion}, {"epoch", epoch}, {"next_batch", next_batch}, {"best_val", best_val},
            {"best_epoch", best_epoch}, {"best_test", best_test}, {"best_test_epoch", best_test_epoch},
            {"acc", acc.to_json()}};
  }
};

nlohmann::json comparable(const TrainConfig& c) {
  auto j = c.to_json();
  for (const char* k : {"out", "threads", "device", "log_every_steps", "checkpoint_every_steps"}) j.erase(k);
  j["data"].erase("prefetch");
  return j;
}

void save_state(const std::filesystem::path& dir, Method& m, const LoopState& st, const TrainConfig& cfg) {
  torch::serialize::OutputArchive ar;
  for (int k = 0; k < m.num_nets(); ++k) {
    torch::serialize::OutputArchive net;
    m.net_module(k).save(net);
    ar.write("net" + std::to_string(k), net);
  }
  m.save(ar);
  auto j = st.to_json();
  j["config"] = comparable(cfg);
  ar.write("state", c10::IValue(j.dump()));
  auto path = dir / "state.pt";
  auto tmp = path;
  tmp += ".tmp";
  try {
    ar.save_to(tmp.string());
  } catch (const c10::Error& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw Error(fmt::format("{}: cannot write checkpoint: {}", path.string(), e.what_without_backtrace()));
  }
  std::filesystem::rename(tmp, path);
}

LoopState load_state(const std::filesystem::path& dir, Method& m, const TrainConfig& cfg) {
  auto path = dir / "state.pt";
  NE_CHECK(std::filesystem::exists(path), CheckpointError, "--resume: no checkpoint {}", path.string());
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path.string());
  } catch (const c10::Error& e) {
    throw CheckpointError(fmt::format("{}: unreadable checkpoint: {}", path.string(), e.what_without_backtrace()));
  }
  c10::IValue sv;
  NE_CHECK(ar.try_read("state", sv) && sv.isString(), CheckpointError, "{}: no training state", path.string());
  auto j = nlohmann::json::parse(sv.toStringRef());
  NE_CHECK(j.value("format_version", 0) == kStateVersion, CheckpointError, "{}: state format_version {} (expected {})",
           path.string(), j.value("format_version", 0), kStateVersion);
  if (j.at("config") != comparable(cfg))
    throw CheckpointError(fmt::format("{}: the checkpoint was written with another configuration; refusing to resume "
                                      "(saved: {}, now: {})",
                                      path.string(), j.at("config").dump(), comparable(cfg).dump()));
  for (int k = 0; k < m.num_nets(); ++k) {
    torch::serialize::InputArchive net;
    ar.read("net" + std::to_string(k), net);
    m.net_module(k).load(net);
  }
  m.load(ar);
  LoopState st;
  st.epoch = j.at("epoch");
  st.next_batch = j.at("next_batch");
  st.best_val = j.at("best_val").get<std::vector<double>>();
  st.best_epoch = j.at("best_epoch").get<std::vector<int>>();
  st.best_test = j.at("best_test");
  st.best_test_epoch = j.at("best_test_epoch");
  st.acc = EpochAcc::from_json(j.at("acc"));
  return st;
}

std::vector<nlohmann::json> read_metrics(const std::filesystem::path& p, int before_epoch) {
  std::vector<nlohmann::json> v;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded() && j.value("epoch", 1 << 30) < before_epoch) v.push_back(j);
  }
  return v;
}

void write_metrics(const std::filesystem::path& p, const std::vector<nlohmann::json>& lines) {
  std::string s;
  for (auto& l : lines) s += l.dump() + "\n";
  fs::write_text_atomic(p, s);
}

}  // namespace

torch::Device parse_device(const std::string& s) {
  if (s == "cpu") return torch::kCPU;
  NE_CHECK(s.rfind("cuda", 0) == 0, ConfigError, "unknown device '{}' (valid: cpu, cuda, cuda:N)", s);
  NE_CHECK(torch::cuda::is_available(), ConfigError,
           "--device {}: CUDA is not available in this build or on this machine (LibTorch {}); use --device cpu", s,
           TORCH_VERSION);
  torch::Device d(s);
  NE_CHECK(!d.has_index() || d.index() < static_cast<int>(torch::cuda::device_count()), ConfigError,
           "--device {}: only {} CUDA device(s)", s, torch::cuda::device_count());
  return d;
}

double label_noise_ratio(const data::Dataset& ds, const std::string& labels) {
  if (labels.empty()) return 0.0;
  auto p = ds.dir() / "labels" / (labels + ".json");
  if (!std::filesystem::exists(p)) return 0.0;
  auto j = json::read_file(p);
  return j.value("realised_rate", j.value("ratio", 0.0));
}

data::LoaderOptions loader_options(const TrainConfig& cfg, bool train, std::vector<data::Modality> modalities) {
  data::LoaderOptions o;
  o.batch_size = train ? cfg.batch_size : cfg.test_batch_size;
  o.shuffle = train && cfg.data.shuffle;
  o.drop_last = train;
  o.augment = train;
  o.window = cfg.data.window;
  o.p_min = cfg.data.p_min;
  o.p_max = cfg.data.p_max;
  o.test_p = cfg.data.test_p;
  o.min_crop = cfg.data.min_crop;
  o.random_rot = cfg.data.random_rot;
  o.rot_theta = cfg.data.rot_theta;
  o.modalities = std::move(modalities);
  o.seed = derive_seed(cfg.seed, 0xDA7A);
  o.prefetch = cfg.data.prefetch;
  o.feeder = cfg.data.feeder;
  o.second_view = train && cfg.method.name == "sop" && cfg.method.sop_consistency > 0;
  return o;
}

TrainOutcome run_training(const TrainConfig& cfg, const RunOptions& ro) {
  return run_training_with(cfg, ro, make_method, {data::parse_modality(cfg.modality)}, {});
}

TrainOutcome run_training_with(const TrainConfig& cfg, const RunOptions& ro, const MethodFactory& factory,
                               const std::vector<data::Modality>& modalities, const std::vector<std::int64_t>& subset) {
  cfg.validate();
  if (cfg.threads > 0) torch::set_num_threads(cfg.threads);  // the config's "threads" (0: the CLI's choice)
  const auto device = parse_device(cfg.device);
  if (cfg.schedule.kind == "step")
    for (int step : cfg.schedule.steps)
      if (step >= cfg.epochs)
        NE_LOG_WARN("[train] {}: schedule step {} never fires within {} epochs (the learning rate does not decay "
                    "there)", cfg.name, step, cfg.epochs);
  data::Dataset ds(cfg.dataset);
  const auto& meta = ds.meta();
  const auto& train_split = ds.split("train");
  const auto& test_split = ds.split("test");
  const auto labels = cfg.labels.empty() ? train_split.labels() : ds.noisy_labels(cfg.labels, "train");
  const auto run_dir = std::filesystem::path(cfg.out) / cfg.name;
  if (!ro.resume && !ro.overwrite && std::filesystem::exists(run_dir / "state.pt"))
    throw ConfigError(fmt::format("run directory {} already holds a run: use --resume to continue it or --overwrite "
                                  "to start over",
                                  run_dir.string()));
  fs::ensure_dir(run_dir);
  json::write_file(run_dir / "config.json", cfg.to_json());

  // validation hold-out from the noisy training labels; optional subset (e.g. MoE's clean set)
  auto vs = make_val_split(labels, meta.num_classes, cfg.val_fraction, cfg.seed);
  std::vector<std::int64_t> train_idx = vs.train;
  if (!subset.empty()) {
    std::vector<char> in(train_split.size(), 0);
    for (auto i : subset) in.at(i) = 1;
    train_idx.clear();
    for (auto i : vs.train)
      if (in[i]) train_idx.push_back(i);
  }
  NE_CHECK(static_cast<int>(train_idx.size()) >= cfg.batch_size, ConfigError,
           "only {} training samples for batch size {}", train_idx.size(), cfg.batch_size);
  std::vector<std::int64_t> repeated;
  for (int r = 0; r < cfg.data.repeat; ++r) repeated.insert(repeated.end(), train_idx.begin(), train_idx.end());

  auto topt = loader_options(cfg, true, modalities);
  topt.subset = repeated;
  data::Loader train_loader(train_split, meta.layout, topt, labels);
  auto vopt = loader_options(cfg, false, modalities);
  vopt.subset = vs.val;
  std::unique_ptr<data::Loader> val_loader;
  if (!vs.val.empty()) val_loader = std::make_unique<data::Loader>(train_split, meta.layout, vopt, labels);
  data::Loader test_loader(test_split, meta.layout, loader_options(cfg, false, modalities));

  auto method = factory(cfg, ds, device);
  const int nets = method->num_nets();
  LoopState st;
  st.best_val.assign(nets, -1.0);
  st.best_epoch.assign(nets, -1);
  if (ro.resume && std::filesystem::exists(run_dir / "state.pt")) {
    st = load_state(run_dir, *method, cfg);
    NE_LOG_INFO("[train] resuming {} at epoch {} batch {}", run_dir.string(), st.epoch + 1, st.next_batch);
  }
  auto metrics = read_metrics(run_dir / "metrics.jsonl", st.epoch);
  const std::int64_t nb = train_loader.batches_per_epoch();
  NE_LOG_INFO("[train] {}: method {} backbone {} modality {}, {} train / {} val / {} test samples, {} batches/epoch, "
              "{} epochs, device {}, {} threads",
              cfg.name, method->name(), cfg.model.backbone, cfg.modality, train_idx.size(), vs.val.size(),
              test_split.size(), nb, cfg.epochs, cfg.device, torch::get_num_threads());

  const int K = meta.num_classes;
  std::int64_t steps_this_process = 0;
  TrainOutcome outcome;
  outcome.run_dir = run_dir;
  install_interrupt_handler();
  for (; st.epoch < cfg.epochs; ++st.epoch, st.next_batch = 0, st.acc = EpochAcc{}) {
    const int e = st.epoch;
    auto lr = lr_at(cfg.optim, cfg.schedule, cfg.epochs, e);
    method->begin_epoch(e, lr.lr, lr.beta1);
    method->set_train(true);
    train_loader.start_epoch(e, st.next_batch);
    Progress prog(fmt::format("[train] epoch {}/{}", e + 1, cfg.epochs), nb, cfg.log_every_steps);
    const auto t0 = std::chrono::steady_clock::now();
    const double secs_before = st.acc.seconds;
    while (auto b = train_loader.next()) {
      if (cfg.schedule.kind == "cosine") method->set_lr(lr_at(cfg.optim, cfg.schedule, cfg.epochs, e, double(b->batch_index) / nb).lr);
      torch::manual_seed(derive_seed(cfg.seed, (static_cast<std::uint64_t>(e) << 32) + b->batch_index));
      auto s = method->train_step(*b, e);
      NE_CHECK(std::isfinite(s.loss), Error, "epoch {} step {}: the loss is not finite ({}); lower the learning rate",
               e + 1, b->batch_index, s.loss);
      st.acc.add(s);
      st.next_batch = b->batch_index + 1;
      if (ro.abort_after_steps > 0 && ++steps_this_process >= ro.abort_after_steps) std::raise(SIGKILL);
      prog.update(st.acc.steps, st.acc.samples,
                  fmt::format("loss {:.3f} acc {:.3f}", st.acc.loss / st.acc.samples, double(st.acc.correct) / st.acc.samples));
      const bool periodic = cfg.checkpoint_every_steps > 0 && st.next_batch % cfg.checkpoint_every_steps == 0 && st.next_batch < nb;
      if (periodic || interrupted()) {
        st.acc.seconds = secs_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        save_state(run_dir, *method, st, cfg);
        if (interrupted()) {
          NE_LOG_INFO("[train] interrupted at epoch {} batch {}: checkpoint written to {}; continue with --resume", e + 1,
                      st.next_batch, (run_dir / "state.pt").string());
          outcome.interrupted = true;
          return outcome;
        }
      }
    }
    st.acc.seconds = secs_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // validation (noisy labels: what a user has) per network; true-label accuracy as a diagnostic
    method->set_train(false);
    nlohmann::json line = {{"epoch", e}, {"lr", lr.lr}, {"train_loss", st.acc.loss / std::max<std::int64_t>(1, st.acc.samples)},
                           {"train_acc", double(st.acc.correct) / std::max<std::int64_t>(1, st.acc.samples)},
                           {"samples_per_s", st.acc.samples / std::max(1e-9, st.acc.seconds)}, {"epoch_s", st.acc.seconds}};
    const auto info = method->epoch_info(e);
    for (auto it = info.begin(); it != info.end(); ++it) line[it.key()] = it.value();
    if (!st.acc.kept.empty()) {
      std::vector<double> frac, prec;
      for (std::size_t k = 0; k < st.acc.kept.size(); ++k) {
        frac.push_back(double(st.acc.kept[k]) / std::max<std::int64_t>(1, st.acc.samples));
        prec.push_back(double(st.acc.kept_clean[k]) / std::max<std::int64_t>(1, st.acc.kept[k]));
      }
      line["kept_fraction"] = frac;
      line["kept_precision"] = prec;
    }
    std::vector<double> val_acc(nets, 0.0), val_true(nets, 0.0), test_acc;
    for (int k = 0; k < nets; ++k) {
      auto predict = [&](const data::Batch& b) { return method->predict(b, k); };
      if (val_loader) {
        auto r = evaluate(*val_loader, predict, K, false);
        val_acc[k] = r.top1;
        val_true[k] = score_tensor_metrics(r.scores, [&] {
                        std::vector<std::int64_t> t;
                        auto idx = r.index.accessor<std::int64_t, 1>();
                        for (std::int64_t i = 0; i < r.index.size(0); ++i) t.push_back(train_split.labels()[idx[i]]);
                        return torch::tensor(t, torch::kLong);
                      }(), K).top1;
      }
      if (val_acc[k] > st.best_val[k] || !val_loader) {
        st.best_val[k] = val_acc[k];
        st.best_epoch[k] = e;
        method->export_net(k, run_dir / fmt::format("net{}_best.pt", k));
      }
      if (cfg.report_test_best) test_acc.push_back(evaluate(test_loader, predict, K, true).top1);
    }
    line["val_acc"] = val_acc;
    line["val_acc_true_labels"] = val_true;
    if (cfg.report_test_best) {
      line["test_acc"] = test_acc;
      const double best_now = *std::max_element(test_acc.begin(), test_acc.end());
      if (best_now > st.best_test) st.best_test = best_now, st.best_test_epoch = e;
    }
    metrics.push_back(line);
    write_metrics(run_dir / "metrics.jsonl", metrics);
    std::string msg = fmt::format("loss {:.4f} train-acc {:.3f}", line["train_loss"].get<double>(),
                                  line["train_acc"].get<double>());
    if (val_loader) {
      msg += " val-acc";
      for (double v : val_acc) msg += fmt::format(" {:.3f}", v);
    }
    if (line.contains("kept_precision")) {
      msg += " kept-precision";
      for (double v : line["kept_precision"]) msg += fmt::format(" {:.3f}", v);
    }
    if (cfg.report_test_best) {
      msg += " test-acc";
      for (double v : test_acc) msg += fmt::format(" {:.3f}", v);
    }
    msg += fmt::format(" lr {:.2e} {:.1f} samples/s", lr.lr, line["samples_per_s"].get<double>());
    prog.finish(msg);
    {
      std::ofstream log(run_dir / "log.txt", std::ios::app);
      log << fmt::format("epoch {}/{} {}\n", e + 1, cfg.epochs, msg);
    }
    st.epoch = e + 1;
    st.next_batch = 0;
    st.acc = EpochAcc{};
    save_state(run_dir, *method, st, cfg);
    st.epoch = e;  // the for-increment moves to e + 1
    if (interrupted()) {
      outcome.interrupted = true;
      return outcome;
    }
  }

  // final evaluation on the test set: last epoch and best validation epoch of every network
  method->set_train(false);
  nlohmann::json result = {{"name", cfg.name}, {"method", method->name()}, {"modality", cfg.modality},
                           {"backbone", cfg.model.backbone}, {"epochs", cfg.epochs}, {"nets", nlohmann::json::array()}};
  const bool use_last = cfg.expert_checkpoint == "last" || !val_loader;
  const auto& final_val = metrics.back()["val_acc"];
  auto score = [&](int k) { return use_last ? final_val[k].get<double>() : st.best_val[k]; };
  int expert = 0;
  for (int k = 1; k < nets; ++k)
    if (score(k) > score(expert)) expert = k;
  EvalResult expert_eval;
  for (int k = 0; k < nets; ++k) {
    method->export_net(k, run_dir / fmt::format("net{}_last.pt", k));
    auto predict = [&](const data::Batch& b) { return method->predict(b, k); };
    auto last = evaluate(test_loader, predict, K, true);
    method->restore_net(k, run_dir / fmt::format("net{}_best.pt", k));
    auto best = evaluate(test_loader, predict, K, true);
    result["nets"].push_back({{"net", k}, {"best_val", st.best_val[k]}, {"best_epoch", st.best_epoch[k]},
                              {"final_val", final_val[k]}, {"test_last", last.to_json()}, {"test_best_val", best.to_json()}});
    if (k == expert) {
      expert_eval = use_last ? last : best;
      result["last"] = last.to_json();
      result["best_val"] = best.to_json();
    }
  }
  const auto chosen = run_dir / fmt::format(use_last ? "net{}_last.pt" : "net{}_best.pt", expert);
  std::filesystem::copy_file(chosen, run_dir / "expert.pt.tmp", std::filesystem::copy_options::overwrite_existing);
  std::filesystem::rename(run_dir / "expert.pt.tmp", run_dir / "expert.pt");
  write_scores(run_dir / "test_scores.npy", expert_eval.scores);
  if (val_loader) {
    // the expert's logits on the (noisy) validation split, for choices made on validation data
    // (e.g. the ensemble weights): rows in val_index.npy order, labels = the noisy labels
    method->restore_net(expert, chosen);
    auto predict = [&](const data::Batch& b) { return method->predict(b, expert); };
    auto v = evaluate(*val_loader, predict, K, false);
    write_scores(run_dir / "val_scores.npy", v.scores);
    std::vector<std::int64_t> vi(v.index.data_ptr<std::int64_t>(), v.index.data_ptr<std::int64_t>() + v.index.numel());
    npy::save(run_dir / "val_index.npy", vi);
  }
  write_confusion_csv(run_dir / "confusion.csv", expert_eval, meta.class_names);
  result["expert_net"] = expert;
  result["expert"] = expert_eval.to_json();
  result["selected"] = use_last ? "last" : "best-val";
  result["test_scores"] = "test_scores.npy (rows = test split order, logits)";
  if (cfg.report_test_best) result["test_best"] = {{"top1", st.best_test}, {"epoch", st.best_test_epoch},
                                                    {"note", "model selection on the test set, for comparison with the paper only"}};
  json::write_file(run_dir / "result.json", result);
  NE_LOG_INFO("[train] {} done: test top-1 {:.4f} at the best-val epoch {} of net {}, {:.4f} at the last epoch; "
              "expert.pt = {}; outputs in {}",
              cfg.name, result["best_val"]["top1"].get<double>(), st.best_epoch[expert] + 1, expert,
              result["last"]["top1"].get<double>(), chosen.filename().string(), run_dir.string());
  outcome.result = result;
  return outcome;
}

}  // namespace ne::train
