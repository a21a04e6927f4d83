#include "train/engine/loaders.h"

#include "common/json_util.h"
#include "common/rng.h"
#include "common/seed_streams.h"

namespace ne::train {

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
  o.seed = derive_seed(cfg.seed, seed_stream::kLoader);
  o.prefetch = cfg.data.prefetch;
  o.feeder = cfg.data.feeder;
  return o;
}

std::vector<std::int64_t> training_labels(const data::Dataset& ds, const std::string& labels) {
  return labels.empty() ? ds.split("train").labels() : ds.noisy_labels(labels, "train");
}

double label_noise_ratio(const data::Dataset& ds, const std::string& labels) {
  if (labels.empty()) return 0.0;
  auto p = ds.dir() / "labels" / (labels + ".json");
  if (!std::filesystem::exists(p)) return 0.0;
  auto j = json::read_file(p);
  return j.value("realised_rate", j.value("ratio", 0.0));
}

std::vector<std::int64_t> repeated(const std::vector<std::int64_t>& idx, int times) {
  std::vector<std::int64_t> out;
  out.reserve(idx.size() * static_cast<std::size_t>(std::max(0, times)));
  for (int r = 0; r < times; ++r) out.insert(out.end(), idx.begin(), idx.end());
  return out;
}

}  // namespace ne::train
