#include <torch/torch.h>

#include "train/methods/moe.h"

#include "common/error.h"
#include "common/fs.h"
#include "common/log.h"
#include "common/seed_streams.h"
#include "dist/world.h"
#include "models/checkpoint_io.h"
#include "train/engine/shard_scoring.h"

namespace ne::train {
namespace {
constexpr int kMoeFormat = 1;
}

MoeMethod::MoeMethod(const MoeConfig& mc, const TrainConfig& cfg, const SkeletonLayout& layout, int persons,
                     torch::Device d)
    : mc_(mc), device_(d) {
  if (!cfg.init_from.empty())  // the experts come trained (their own runs take init_from); the gate is no backbone
    NE_LOG_WARN("[moe] init_from {} is not used: the CM-MoE's experts are loaded from their checkpoints and its "
                "gate is not a backbone of that shape; warm-start the experts' training runs instead", cfg.init_from);
  models::Classifier ex[3];
  const std::filesystem::path paths[3] = {mc.joint, mc.bone, mc.motion};
  int channels = 0;  // per modality: 3 (x, y, z) or 2 (2-D skeletons); the gate sees all three modalities
  for (int k = 0; k < 3; ++k) {
    auto loaded = models::load_classifier(paths[k], d);
    NE_CHECK(k == 0 || loaded.first.in_channels == channels, ConfigError,
             "moe: expert {} takes {} input channels, expert {} takes {}: the three experts must come from one dataset",
             paths[k].string(), loaded.first.in_channels, paths[0].string(), channels);
    channels = loaded.first.in_channels;
    num_classes_ = loaded.first.num_classes;
    experts_use_dropout_ = experts_use_dropout_ || loaded.first.dropout > 0;
    ex[k] = loaded.second;
  }
  models::GateOptions go;
  go.in_channels = 3 * channels;
  go.num_joints = layout.num_joints;
  go.persons = persons;
  go.base_channels = mc.gate_base_channels;
  go.dropout = mc.gate_dropout;
  torch::manual_seed(cfg.seed + seed_stream::kGateInit);
  moe_ = models::MoE(ex[0], ex[1], ex[2], models::Gate(go, layout), mc.fuse);
  moe_->set_experts_frozen(!mc.unfreeze_experts);
  moe_->to(d);
  std::vector<torch::Tensor> params;
  for (auto& p : moe_->parameters())
    if (p.requires_grad()) params.push_back(p);
  opt_ = make_optimizer(params, cfg.optim);
  NE_CHECK(!(mc.cache_experts && mc.unfreeze_experts), ConfigError, "--cache-experts needs frozen experts");
}

void MoeMethod::build_cache(data::Loader& loader) {
  moe_->train(false);
  // rows: the split position, then the three experts' logits (a multi-process job shares the work)
  const auto rows = score_all(loader, [&](const data::Batch& b) {
    auto lj = moe_->experts[0]->forward(b.x[0].to(device_));
    auto lb = moe_->experts[1]->forward(b.x[1].to(device_));
    auto lm = moe_->experts[2]->forward(b.x[2].to(device_));
    return torch::cat({b.index.to(torch::kDouble).unsqueeze(1), torch::stack({lj, lb, lm}, 1).reshape({lj.size(0), -1})
                                                                     .to(torch::kCPU).to(torch::kDouble)}, 1);
  }, 1 + 3 * num_classes_);
  for (std::int64_t i = 0; i < rows.size(0); ++i)
    cache_[static_cast<std::int64_t>(rows[i][0].item<double>())] =
        rows[i].narrow(0, 1, 3 * num_classes_).to(torch::kFloat).reshape({3, num_classes_});
  NE_LOG_INFO("[moe] cached expert logits for {} samples (experts frozen, un-augmented)", cache_.size());
}

models::MoeOutput MoeMethod::fused(const data::Batch& b, bool use_cache) {
  if (!use_cache || cache_.empty()) return moe_->forward(b.x.at(0).to(device_), b.x.at(1).to(device_), b.x.at(2).to(device_));
  std::vector<torch::Tensor> rows;
  for (std::int64_t i = 0; i < b.index.size(0); ++i) rows.push_back(cache_.at(b.index[i].item<std::int64_t>()));
  auto logits = torch::stack(rows).to(device_);  // (B, 3, K)
  auto w = moe_->gate->forward(torch::cat({b.x[0], b.x[1], b.x[2]}, 1).to(device_));  // (B, 3)
  return moe_->fuse_outputs({logits.select(1, 0), logits.select(1, 1), logits.select(1, 2)}, w);
}

torch::Tensor MoeMethod::predict(const data::Batch& b, int) { return fused(b, false).logits; }

void MoeMethod::begin_epoch(const EpochPlan& plan) { set_lr(plan.lr); }

void MoeMethod::reset_epoch_stats() {
  weight_sum_.zero_();
  weight_count_ = 0;
}

void MoeMethod::reduce_epoch_stats() {
  auto t = torch::cat({weight_sum_.to(torch::kDouble), torch::tensor({double(weight_count_)}, torch::kDouble)});
  dist::allreduce_sum(t);
  weight_sum_ = t.narrow(0, 0, 3).to(torch::kFloat);
  weight_count_ = static_cast<std::int64_t>(t[3].item<double>());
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
  std::array<torch::Tensor, 3> logits;
  if (parallel) {
    auto xj = b.x.at(0).to(device_), xb = b.x.at(1).to(device_), xm = b.x.at(2).to(device_);
    torch::Tensor w;
    pair_->run([&] { w = moe_->gate_weights(xj, xb, xm), logits[0] = moe_->expert_logits(0, xj); },
               [&] { logits[1] = moe_->expert_logits(1, xb), logits[2] = moe_->expert_logits(2, xm); });
    out = moe_->fuse_outputs(logits, w);
  } else {
    out = fused(b, mc_.cache_experts);
  }
  auto loss = torch::nn::functional::cross_entropy(out.logits, y);
  std::function<void()> split_backward;
  if (parallel && mc_.unfreeze_experts)
    split_backward = [&] {  // the gradients at the gate's weights and the experts' logits, then each part's backward
      auto g = torch::autograd::grad({loss}, {out.weights, logits[0], logits[1], logits[2]});
      pair_->run([&] { torch::autograd::backward({out.weights, logits[0]}, {g[0], g[1]}); },
                 [&] { torch::autograd::backward({logits[1], logits[2]}, {g[2], g[3]}); });
    };
  StepStats s;
  s.skipped = !backward_and_step(loss, {opt_.get()}, split_backward);
  s.samples = y.size(0);
  s.loss = loss.item<double>() * s.samples;
  s.correct = out.logits.argmax(1).eq(y).sum().item<std::int64_t>();
  if (s.skipped) return s;
  weight_sum_ += out.weights.detach().sum(0).to(torch::kCPU);
  weight_count_ += y.size(0);
  return s;
}

nlohmann::json MoeMethod::epoch_info(int) const {
  std::vector<double> w(3, 0.0);
  if (weight_count_ > 0)
    for (int k = 0; k < 3; ++k) w[k] = weight_sum_[k].item<double>() / weight_count_;
  return {{"mean_gate_weight", {{"joint", w[0]}, {"bone", w[1]}, {"motion", w[2]}}}};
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
  nlohmann::json meta = {{"format_version", kMoeFormat},
                         {"kind", "noiseerasar-moe"},
                         {"fuse", mc_.fuse},
                         {"experts_frozen", !mc_.unfreeze_experts},
                         {"gate", {{"base_channels", mc_.gate_base_channels}, {"dropout", mc_.gate_dropout},
                                   {"num_joints", moe_->gate->opt.num_joints}, {"persons", moe_->gate->opt.persons},
                                   {"in_channels", moe_->gate->opt.in_channels}}},
                         {"experts", {mc_.joint.string(), mc_.bone.string(), mc_.motion.string()}}};
  ar.write("__noiseerasar_meta__", c10::IValue(meta.dump()));
  torch::serialize::OutputArchive m;
  moe_->save(m);
  ar.write("moe", m);
  models::save_archive_atomic(ar, path);
  // the expert specs are needed to rebuild the module: keep copies of the expert checkpoints,
  // written once per process (not kept from an earlier run in the directory, whose experts may
  // have been other networks)
  const std::filesystem::path src[3] = {mc_.joint, mc_.bone, mc_.motion};
  const char* names[3] = {"joint", "bone", "motion"};
  for (int k = 0; k < 3; ++k) {
    auto dst = path.parent_path() / fmt::format("expert_{}.pt", names[k]);
    if (!expert_copies_written_) fs::copy_atomic(src[k], dst);
  }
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
  const char* names[3] = {"joint", "bone", "motion"};
  models::Classifier ex[3];
  models::ModelSpec spec;
  for (int k = 0; k < 3; ++k) {
    auto p = path.parent_path() / fmt::format("expert_{}.pt", names[k]);
    auto loaded = models::load_classifier(p, device);
    spec = loaded.first;
    ex[k] = loaded.second;
  }
  models::GateOptions go;
  go.base_channels = meta["gate"]["base_channels"];
  go.dropout = meta["gate"]["dropout"];
  go.num_joints = meta["gate"]["num_joints"];
  go.persons = meta["gate"]["persons"];
  go.in_channels = meta["gate"].value("in_channels", 9);  // absent before 2-D gates
  auto moe = models::MoE(ex[0], ex[1], ex[2], models::Gate(go, spec.layout), models::parse_moe_fuse(meta["fuse"]));
  torch::serialize::InputArchive m;
  ar.read("moe", m);
  moe->load(m);
  moe->set_experts_frozen(meta.value("experts_frozen", true));
  moe->to(device);
  moe->train(false);
  return moe;
}

}  // namespace ne::train
