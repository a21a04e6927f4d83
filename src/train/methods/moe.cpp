#include <torch/torch.h>

#include <cmath>

#include "train/methods/moe.h"

#include "common/error.h"
#include "common/fs.h"
#include "common/log.h"
#include "common/seed_streams.h"
#include "models/checkpoint_io.h"
#include "train/engine/shard_scoring.h"
#include "train/methods/coteach.h"

namespace ne::train {
namespace {
constexpr int kMoeFormat = 1;
}

void MoeConfig::validate() const {
  NE_CHECK(std::isfinite(forget_rate) && forget_rate >= 0 && forget_rate < 1, ConfigError,
           "moe.forget_rate {} is outside [0, 1)", forget_rate);
  NE_CHECK(std::isfinite(noise_correction) && noise_correction >= 0 && noise_correction < 1, ConfigError,
           "moe.noise_correction {} is outside [0, 1)", noise_correction);
}

MoeMethod::MoeMethod(const MoeConfig& mc, const TrainConfig& cfg, const SkeletonLayout& layout, int persons,
                     torch::Device d)
    : mc_(mc), device_(d) {
  mc.validate();
  if (!cfg.init_from.empty())  // the experts come trained (their own runs take init_from); the gate is no backbone
    NE_LOG_WARN("[moe] init_from {} is not used: the CM-MoE's experts are loaded from their checkpoints and its "
                "gate is not a backbone of that shape; warm-start the experts' training runs instead", cfg.init_from);
  NE_CHECK(!mc.experts.empty(), ConfigError, "moe: no expert checkpoint given");
  std::vector<models::Classifier> ex;
  std::vector<std::string> names;
  int channels = 0;  // per modality: 3 (x, y, z) or 2 (2-D skeletons); the gate sees every expert's modality
  for (const auto& [m, path] : mc.experts) {
    auto loaded = models::load_classifier(path, d);
    NE_CHECK(ex.empty() || loaded.first.in_channels == channels, ConfigError,
             "moe: expert {} takes {} input channels, expert {} takes {}: the experts must come from one dataset",
             path.string(), loaded.first.in_channels, mc.experts.values().front().string(), channels);
    channels = loaded.first.in_channels;
    num_classes_ = loaded.first.num_classes;
    experts_use_dropout_ = experts_use_dropout_ || loaded.first.dropout > 0;
    ex.push_back(loaded.second);
    names.emplace_back(data::modality_name(m));
    modalities_.push_back(m);
  }
  const auto E = static_cast<std::int64_t>(ex.size());
  weight_sum_ = torch::zeros({E});
  models::GateOptions go;
  go.in_channels = E * channels;
  go.num_experts = E;
  go.num_joints = layout.num_joints;
  go.persons = persons;
  go.base_channels = mc.gate_base_channels;
  go.dropout = mc.gate_dropout;
  torch::manual_seed(cfg.seed + seed_stream::kGateInit);
  moe_ = models::MoE(std::move(ex), std::move(names), models::Gate(go, layout), mc.fuse);
  moe_->set_experts_frozen(!mc.unfreeze_experts);
  moe_->to(d);
  std::vector<torch::Tensor> params;
  for (auto& p : moe_->parameters())
    if (p.requires_grad()) params.push_back(p);
  opt_ = make_optimizer(params, cfg.optim);
  NE_CHECK(!(mc.cache_experts && mc.unfreeze_experts), ConfigError, "--cache-experts needs frozen experts");
  NE_CHECK(mc.noise_correction < double(num_classes_ - 1) / double(num_classes_), ConfigError,
           "moe.noise_correction {} must be below (C - 1) / C = {:.3f} for {} classes: at or above it the observed "
           "label says nothing about the true one", mc.noise_correction,
           double(num_classes_ - 1) / double(num_classes_), num_classes_);
}

void MoeMethod::build_cache(data::Loader& loader) {
  moe_->train(false);
  // rows: the split position, then the experts' logits (a multi-process job shares the work)
  const auto E = static_cast<std::int64_t>(moe_->experts.size());
  const auto rows = score_all(parallel(), loader, [&](const data::Batch& b) {
    std::vector<torch::Tensor> logits;
    for (std::int64_t k = 0; k < E; ++k) logits.push_back(moe_->experts[k]->forward(b.x[k].to(device_)));
    return torch::cat({b.index.to(torch::kDouble).unsqueeze(1), torch::stack(logits, 1).reshape({logits[0].size(0), -1})
                                                                     .to(torch::kCPU).to(torch::kDouble)}, 1);
  }, 1 + E * num_classes_);
  for (std::int64_t i = 0; i < rows.size(0); ++i)
    cache_[static_cast<std::int64_t>(rows[i][0].item<double>())] =
        rows[i].narrow(0, 1, E * num_classes_).to(torch::kFloat).reshape({E, num_classes_});
  NE_LOG_INFO("[moe] cached expert logits for {} samples (experts frozen, un-augmented)", cache_.size());
}

models::MoeOutput MoeMethod::fused(const data::Batch& b, bool use_cache) {
  const auto E = moe_->experts.size();
  const bool cached = use_cache && !cache_.empty();
  std::vector<torch::Tensor> xs;  // on the device, or (cached: the gate's input alone) where they are
  for (std::size_t k = 0; k < E; ++k) xs.push_back(cached ? b.x.at(k) : b.x.at(k).to(device_));
  if (!cached) return moe_->forward(xs);
  std::vector<torch::Tensor> rows;
  for (std::int64_t i = 0; i < b.index.size(0); ++i) rows.push_back(cache_.at(b.index[i].item<std::int64_t>()));
  auto logits = torch::stack(rows).to(device_);  // (B, E, K)
  auto w = moe_->gate->forward(torch::cat(xs, 1).to(device_));  // (B, E)
  std::vector<torch::Tensor> per_expert;
  for (std::size_t k = 0; k < E; ++k) per_expert.push_back(logits.select(1, static_cast<std::int64_t>(k)));
  return moe_->fuse_outputs(per_expert, w);
}

torch::Tensor MoeMethod::per_sample_loss(const torch::Tensor& logits, const torch::Tensor& y) const {
  namespace F = torch::nn::functional;
  auto ce = F::cross_entropy(logits, y, F::CrossEntropyFuncOptions().reduction(torch::kNone));
  const double rho = mc_.noise_correction;
  if (rho <= 0) return ce;
  const double C = static_cast<double>(num_classes_);
  const double floor = rho / (C - 1), slope = 1.0 - rho * C / (C - 1);  // q_y = floor + slope p_y
  return -torch::log(slope * torch::exp(-ce) + floor);  // floor > 0: never log(0)
}

torch::Tensor MoeMethod::predict(const data::Batch& b, int) { return fused(b, false).logits; }

void MoeMethod::begin_epoch(const EpochPlan& plan) { set_lr(plan.lr); }

void MoeMethod::reset_epoch_stats() {
  weight_sum_.zero_();
  weight_count_ = 0;
}

void MoeMethod::reduce_epoch_stats(Parallel& p) {
  auto t = torch::cat({weight_sum_.to(torch::kDouble), torch::tensor({double(weight_count_)}, torch::kDouble)});
  p.allreduce_sum(t);
  const auto E = weight_sum_.size(0);
  weight_sum_ = t.narrow(0, 0, E).to(torch::kFloat);
  weight_count_ = static_cast<std::int64_t>(t[E].item<double>());
}

void MoeMethod::set_lr(double lr) { set_optimizer_lr(*opt_, lr, 0.9); }

bool MoeMethod::set_parallel_nets(bool on) {
  if (experts_use_dropout_) return false;  // the experts' and the gate's draws would interleave at random
  if (on != pair_->parallel()) pair_ = std::make_unique<PairExecutor>(on);
  return true;
}

StepStats MoeMethod::train_step(const data::Batch& b, int) {
  auto y = b.y.to(device_);
  const bool parallel = pair_->parallel() && !(mc_.cache_experts && !cache_.empty());
  models::MoeOutput out;
  const auto E = moe_->experts.size();
  std::vector<torch::Tensor> logits(E);
  if (parallel) {  // the gate and the first expert beside the other experts
    std::vector<torch::Tensor> xs;
    for (std::size_t k = 0; k < E; ++k) xs.push_back(b.x.at(k).to(device_));
    torch::Tensor w;
    pair_->run([&] { w = moe_->gate_weights(xs), logits[0] = moe_->expert_logits(0, xs[0]); },
               [&] {
                 for (std::size_t k = 1; k < E; ++k) logits[k] = moe_->expert_logits(static_cast<int>(k), xs[k]);
               });
    out = moe_->fuse_outputs(logits, w);
  } else {
    out = fused(b, mc_.cache_experts);
  }
  // with forget_rate the batch's loss is the mean over its small-loss samples (`per`: every sample's)
  torch::Tensor per, loss;
  if (mc_.forget_rate > 0 || mc_.noise_correction > 0) {
    per = per_sample_loss(out.logits, y);
    loss = mc_.forget_rate > 0 ? per.index_select(0, small_loss_indices(per, mc_.forget_rate)).mean() : per.mean();
  } else {
    loss = torch::nn::functional::cross_entropy(out.logits, y);
  }
  std::function<void()> split_backward;
  if (parallel && mc_.unfreeze_experts)
    split_backward = [&] {  // the gradients at the gate's weights and the experts' logits, then each part's backward
      std::vector<torch::Tensor> wrt = {out.weights};
      wrt.insert(wrt.end(), logits.begin(), logits.end());
      auto g = torch::autograd::grad({loss}, wrt);
      pair_->run([&] { torch::autograd::backward({out.weights, logits[0]}, {g[0], g[1]}); },
                 [&] {
                   if (E > 1)
                     torch::autograd::backward(std::vector<torch::Tensor>(logits.begin() + 1, logits.end()),
                                               std::vector<torch::Tensor>(g.begin() + 2, g.end()));
                 });
    };
  StepStats s;
  s.skipped = !backward_and_step(loss, {opt_.get()}, split_backward);
  s.samples = y.size(0);
  s.loss = per.defined() ? per.detach().sum().item<double>() : loss.item<double>() * s.samples;  // every sample's
  s.correct = out.logits.argmax(1).eq(y).sum().item<std::int64_t>();
  if (s.skipped) return s;
  weight_sum_ += out.weights.detach().sum(0).to(torch::kCPU);
  weight_count_ += y.size(0);
  return s;
}

nlohmann::json MoeMethod::epoch_info(int) const {
  data::PerModality<double> w;
  for (std::size_t k = 0; k < modalities_.size(); ++k)
    w.set(modalities_[k], weight_count_ > 0 ? weight_sum_[k].item<double>() / weight_count_ : 0.0);
  return {{"mean_gate_weight", w}};
}

void MoeMethod::save(torch::serialize::OutputArchive& ar) {
  torch::serialize::OutputArchive o;
  opt_->save(o);
  ar.write("optim0", o);
  ar.write("moe_epoch_weight_sum", weight_sum_, /*is_buffer=*/true);
  ar.write("moe_epoch_weight_count", torch::tensor({weight_count_}, torch::kLong), /*is_buffer=*/true);
}

void MoeMethod::load(torch::serialize::InputArchive& ar) {
  torch::serialize::InputArchive o;
  ar.read("optim0", o);
  opt_->load(o);
  torch::Tensor s, c;
  try {
    ar.read("moe_epoch_weight_sum", s, /*is_buffer=*/true);
    ar.read("moe_epoch_weight_count", c, /*is_buffer=*/true);
  } catch (const c10::Error&) {
    throw CheckpointError("moe: the resume state has no gate-weight statistics (not written by the MoE stage?)");
  }
  weight_sum_ = s.to(torch::kFloat).clone();
  weight_count_ = c.item<std::int64_t>();
}

void MoeMethod::export_net(int, const std::filesystem::path& path) {
  torch::serialize::OutputArchive ar;
  std::vector<std::string> experts;
  for (const auto& p : mc_.experts.values()) experts.push_back(p.string());
  nlohmann::json meta = {{"format_version", kMoeFormat},
                         {"kind", "noiseerasar-moe"},
                         {"fuse", mc_.fuse},
                         {"experts_frozen", !mc_.unfreeze_experts},
                         {"gate", {{"base_channels", mc_.gate_base_channels}, {"dropout", mc_.gate_dropout},
                                   {"num_joints", moe_->gate->opt.num_joints}, {"persons", moe_->gate->opt.persons},
                                   {"in_channels", moe_->gate->opt.in_channels}}},
                         {"experts", experts},
                         {"modalities", moe_->names}};
  ar.write("__noiseerasar_meta__", c10::IValue(meta.dump()));
  torch::serialize::OutputArchive m;
  moe_->save(m);
  ar.write("moe", m);
  models::save_archive_atomic(ar, path);
  // the expert specs are needed to rebuild the module: keep copies of the expert checkpoints,
  // written once per process (not kept from an earlier run in the directory, whose experts may
  // have been other networks)
  if (!expert_copies_written_)
    for (const auto& [m, src] : mc_.experts)
      fs::copy_atomic(src, path.parent_path() / fmt::format("expert_{}.pt", data::modality_name(m)));
  expert_copies_written_ = true;
}

void MoeMethod::restore_net(int, const std::filesystem::path& path) {
  torch::serialize::InputArchive ar;
  ar.load_from(path.string());
  torch::serialize::InputArchive m;
  ar.read("moe", m);
  moe_->load(m);
  moe_->set_experts_frozen(!mc_.unfreeze_experts);
}

models::MoE load_moe(const std::filesystem::path& path, torch::Device device) {
  NE_CHECK(std::filesystem::exists(path), CheckpointError, "{}: no such MoE checkpoint", path.string());
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path.string());
  } catch (const c10::Error& e) {
    throw CheckpointError(fmt::format("{}: unreadable: {}", path.string(), e.what_without_backtrace()));
  }
  c10::IValue mv;
  NE_CHECK(ar.try_read("__noiseerasar_meta__", mv) && mv.isString(), CheckpointError, "{}: not a noiseerasar MoE checkpoint",
           path.string());
  auto meta = nlohmann::json::parse(mv.toStringRef());
  NE_CHECK(meta.value("kind", "") == "noiseerasar-moe" && meta.value("format_version", 0) == kMoeFormat, CheckpointError,
           "{}: not a noiseerasar MoE checkpoint of format {}", path.string(), kMoeFormat);
  // the experts' modalities, in the gate's order (absent from checkpoints written before a gate
  // could fuse other streams than joint, bone and motion)
  std::vector<std::string> streams;
  for (const auto m : data::kStreams) streams.emplace_back(data::modality_name(m));
  const auto names = meta.value("modalities", streams);
  std::vector<models::Classifier> ex;
  models::ModelSpec spec;
  for (const auto& name : names) {
    auto loaded = models::load_classifier(path.parent_path() / fmt::format("expert_{}.pt", name), device);
    spec = loaded.first;
    ex.push_back(loaded.second);
  }
  models::GateOptions go;
  go.base_channels = meta["gate"]["base_channels"];
  go.dropout = meta["gate"]["dropout"];
  go.num_joints = meta["gate"]["num_joints"];
  go.persons = meta["gate"]["persons"];
  go.in_channels = meta["gate"].value("in_channels", 9);  // absent before 2-D gates
  go.num_experts = static_cast<std::int64_t>(ex.size());
  auto moe = models::MoE(std::move(ex), names, models::Gate(go, spec.layout), models::parse_moe_fuse(meta["fuse"]));
  torch::serialize::InputArchive m;
  ar.read("moe", m);
  moe->load(m);
  moe->set_experts_frozen(meta.value("experts_frozen", true));
  moe->to(device);
  moe->train(false);
  return moe;
}

}  // namespace ne::train
