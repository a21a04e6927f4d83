#include <torch/torch.h>

#include "train/pipeline/moe_report.h"

#include "common/json_util.h"
#include "common/log.h"
#include "train/engine/device.h"
#include "train/engine/loaders.h"

namespace ne::train {

nlohmann::json GateWeights::to_json() const {
  nlohmann::json j = mean;
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t c = 0; c < per_class.size(); ++c) {
    nlohmann::json row = per_class[c];
    row["class"] = c;
    rows.push_back(row);
  }
  j["per_class"] = rows;
  return j;
}

GateWeights gate_weights(models::MoE& moe, data::Loader& loader, int K, torch::Device device) {
  const auto E = static_cast<std::int64_t>(moe->experts.size());
  auto sum = torch::zeros({K, E}, torch::kDouble);
  auto cnt = torch::zeros({K}, torch::kDouble);
  {
    torch::NoGradGuard ng;
    loader.start_epoch(0);
    while (auto b = loader.next()) {
      std::vector<torch::Tensor> xs;
      for (const auto& x : b->x) xs.push_back(x.to(device));
      auto w = moe->forward(xs).weights.to(torch::kCPU).to(torch::kDouble);
      sum.index_add_(0, b->y_true, w);
      cnt.index_add_(0, b->y_true, torch::ones({b->y_true.size(0)}, torch::kDouble));
    }
  }
  std::vector<data::Modality> mods;
  for (const auto& name : moe->names) mods.push_back(data::parse_modality(name));
  auto per_modality = [&](const torch::Tensor& row) {
    data::PerModality<double> p;
    for (std::int64_t k = 0; k < E; ++k) p.set(mods[k], row[k].item<double>());
    return p;
  };
  GateWeights g;
  g.mean = per_modality(sum.sum(0) / cnt.sum());
  for (int c = 0; c < K; ++c) g.per_class.push_back(per_modality(sum[c] / std::max(1.0, cnt[c].item<double>())));
  return g;
}

void IdentityFileWriter::on_start(const TrainContext& ctx, int) {
  if (ctx.process.writes()) json::write_file(ctx.run_dir / file_, identity_);
}

void GateWeightsReport::on_finish(const TrainContext& ctx, nlohmann::json& result) {
  ctx.process.parallel->barrier();  // multi-process jobs: rank 0 has exported expert.pt
  const auto device = parse_device(ctx.cfg.device);
  auto moe = load_moe(ctx.run_dir / "expert.pt", device);
  data::Loader test(ctx.ds.split("test"), ctx.ds.meta().layout, loader_options(ctx.cfg, false, ctx.modalities));
  const auto g = gate_weights(moe, test, ctx.ds.meta().num_classes, device);
  result["gate_weights_test"] = g.to_json();
  result["method"] = "noiseerasar-moe";
  result["clean_set_size"] = clean_size_;
  result["experts_frozen"] = !mc_.unfreeze_experts;
  result["fuse"] = mc_.fuse;
  std::string line;
  for (const auto& [m, w] : g.mean) line += fmt::format(" {} {:.3f}", data::modality_name(m), w);
  NE_LOG_INFO("[moe] mean gate weights on test:{}", line);
}

}  // namespace ne::train
