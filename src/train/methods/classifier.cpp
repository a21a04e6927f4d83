#include <torch/torch.h>

#include "train/methods/classifier.h"

#include <optional>

#include "common/log.h"
#include "common/rng.h"
#include "common/seed_streams.h"
#include "data/kinds.h"
#include "models/checkpoint_io.h"
#include "models/encoder_io.h"

namespace ne::train {

ClassifierMethod::ClassifierMethod(const models::ModelSpec& spec, const TrainConfig& cfg, int n, torch::Device device)
    : spec_(spec), device_(device), beta1_(cfg.optim.beta1) {
  std::optional<models::BackboneFile> init;  // train.init_from: a pretrained backbone for every network
  if (!cfg.init_from.empty()) {
    init = models::read_backbone_file(cfg.init_from);
    models::check_backbone_compatible(*init, spec, data::modality_name(cfg.modality), "train.init_from");
  }
  for (int k = 0; k < n; ++k) {
    torch::manual_seed(derive_seed(cfg.seed, seed_stream::kNetInit + k));  // each network its own initialisation
    auto net = models::make_classifier(spec);
    if (init) models::load_backbone(*net, *init);  // the head keeps its fresh initialisation
    net->to(device_);
    opts_.push_back(make_optimizer(net->parameters(), cfg.optim));
    nets_.push_back(net);
  }
  if (init)
    NE_LOG_INFO("[train] init_from {}: the pretrained {} backbone in {} network(s), classifier head(s) fresh",
                cfg.init_from, models::backbone_name(spec.backbone), n);
}

torch::Tensor ClassifierMethod::predict(const data::Batch& b, int k) { return nets_.at(k)->forward(b.x.at(0).to(device_)); }

void ClassifierMethod::begin_epoch(const EpochPlan& plan) {
  beta1_ = plan.beta1;
  set_lr(plan.lr);
}

void ClassifierMethod::set_lr(double lr) {
  for (auto& o : opts_) set_optimizer_lr(*o, lr, beta1_);
}

void ClassifierMethod::set_train(bool train) {
  for (auto& n : nets_) n->train(train);
}

void ClassifierMethod::save(torch::serialize::OutputArchive& ar) {
  for (std::size_t k = 0; k < opts_.size(); ++k) {
    torch::serialize::OutputArchive o;
    opts_[k]->save(o);
    ar.write("optim" + std::to_string(k), o);
  }
}

void ClassifierMethod::load(torch::serialize::InputArchive& ar) {
  for (std::size_t k = 0; k < opts_.size(); ++k) {
    torch::serialize::InputArchive o;
    ar.read("optim" + std::to_string(k), o);
    opts_[k]->load(o);
  }
}

void ClassifierMethod::export_net(int k, const std::filesystem::path& path) {
  models::save_classifier(path, spec_, *nets_.at(k));
}

void ClassifierMethod::restore_net(int k, const std::filesystem::path& path) {
  auto loaded = models::load_classifier(path, device_).second;
  torch::NoGradGuard ng;
  auto dst = nets_.at(k)->named_parameters(true);
  for (auto& p : loaded->named_parameters(true)) dst[p.key()].copy_(p.value());
  auto dbuf = nets_.at(k)->named_buffers(true);
  for (auto& b : loaded->named_buffers(true)) dbuf[b.key()].copy_(b.value());
}

}  // namespace ne::train
