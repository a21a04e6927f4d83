#include <torch/torch.h>

#include "train/engine/train_state.h"


#include "models/checkpoint_io.h"
#include "common/error.h"
#include "common/fs.h"

namespace ne::train {
namespace {
// 2: observers' state replaced the fixed best-val fields; method statistics moved into the method
constexpr int kStateVersion = 2;
}  // namespace

void EpochSums::add(const StepStats& s) {
  loss += s.loss;
  samples += s.samples;
  correct += s.correct;
  ++steps;
}

nlohmann::json EpochSums::to_json() const {
  return {{"loss", loss}, {"samples", samples}, {"correct", correct}, {"steps", steps}, {"seconds", seconds}, {"skipped", skipped}};
}

EpochSums EpochSums::from_json(const nlohmann::json& j) {
  EpochSums a;
  a.loss = j.at("loss");
  a.samples = j.at("samples");
  a.correct = j.at("correct");
  a.steps = j.at("steps");
  a.seconds = j.at("seconds");
  a.skipped = j.value("skipped", std::int64_t{0});  // absent in checkpoints written before --nan-policy
  return a;
}

nlohmann::json resumable_config(const TrainConfig& c) {
  auto j = c.to_json();
  // speed, logging and failure policy: the numbers are the same either way (parallel_nets: the two
  // networks of a pair on two threads or one after the other; `run --jobs` switches it)
  for (const char* k : {"out", "threads", "device", "log_every_steps", "checkpoint_every_steps", "description",
                        "nan_policy", "parallel_nets"})
    j.erase(k);
  j["data"].erase("prefetch");
  return j;
}

bool resumes_with(const nlohmann::json& saved, const TrainConfig& cfg) {
  // the saved configuration completed with today's defaults: a key added since (at its default)
  // does not make an older state unresumable; an unknown key or another value does
  nlohmann::json completed = saved;
  try {
    TrainConfig s;
    s.merge_json(saved, "saved config");
    completed = resumable_config(s);
  } catch (const Error&) {
  }
  return completed == resumable_config(cfg);
}

void save_state(const std::filesystem::path& dir, Method& m, const LoopState& st, const TrainConfig& cfg,
                int processes) {
  torch::serialize::OutputArchive ar;
  for (int k = 0; k < m.num_nets(); ++k) {
    torch::serialize::OutputArchive net;
    m.net_module(k).save(net);
    ar.write("net" + std::to_string(k), net);
  }
  m.save(ar);
  nlohmann::json j = {{"format_version", kStateVersion}, {"epoch", st.epoch},    {"next_batch", st.next_batch},
                      {"sums", st.sums.to_json()},       {"observers", st.observers}, {"config", resumable_config(cfg)},
                      {"processes", processes}};
  if (!st.loss_scaler.is_null()) j["loss_scaler"] = st.loss_scaler;
  ar.write("state", c10::IValue(j.dump()));
  const auto path = dir / "state.pt";
  models::save_archive_atomic(ar, path);
}

LoopState load_state(const std::filesystem::path& dir, Method& m, const TrainConfig& cfg, int processes) {
  const auto path = dir / "state.pt";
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
  NE_CHECK(j.value("format_version", 0) == kStateVersion, CheckpointError,
           "{}: state format_version {} (expected {}); start the run over with --overwrite", path.string(),
           j.value("format_version", 0), kStateVersion);
  if (!resumes_with(j.at("config"), cfg))
    throw CheckpointError(fmt::format("{}: the checkpoint was written with another configuration; refusing to resume "
                                      "(saved: {}, now: {})",
                                      path.string(), j.at("config").dump(), resumable_config(cfg).dump()));
  for (int k = 0; k < m.num_nets(); ++k) {
    torch::serialize::InputArchive net;
    ar.read("net" + std::to_string(k), net);
    m.net_module(k).load(net);
  }
  m.load(ar);
  LoopState st;
  st.epoch = j.at("epoch");
  st.next_batch = j.at("next_batch");
  // mid-epoch, every process's position in its shard of the epoch depends on the number of processes
  const int saved_procs = j.value("processes", 1);
  NE_CHECK(st.next_batch == 0 || saved_procs == processes, CheckpointError,
           "{}: written mid-epoch (epoch {} batch {}) by a job of {} process(es); resume it with {} (this job has {}), "
           "or from an epoch's end", path.string(), st.epoch + 1, st.next_batch, saved_procs, saved_procs,
           processes);
  st.sums = EpochSums::from_json(j.at("sums"));
  st.observers = j.at("observers");
  st.loss_scaler = j.value("loss_scaler", nlohmann::json());
  return st;
}

}  // namespace ne::train
