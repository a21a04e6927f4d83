#include "train/noise_labels.h"

#include "common/error.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/descriptors.h"

namespace ne::train {

nlohmann::json write_noisy_labels(const data::Dataset& ds, const noise::NoiseOptions& o, const std::string& name,
                                  const std::string& split) {
  NE_CHECK(split != "test", ConfigError, "refusing to corrupt the test split");
  auto path = data::noisy_label_path(ds.dir(), name);  // validates the name
  const auto& sp = ds.split(split);
  std::vector<float> feats;
  int D = 0;
  if (o.type == noise::NoiseType::instance) feats = data::sequence_descriptors(sp, ds.meta(), &D);
  auto res = noise::inject(sp.labels(), ds.meta().num_classes, o, &feats, D);
  auto report = res.to_json(o);
  report["dataset"] = ds.meta().name;
  report["split"] = split;
  report["name"] = name;
  report["true_labels_fingerprint"] = data::labels_fingerprint(sp.labels());
  npy::save(path, res.labels);
  json::write_file(path.parent_path() / (name + ".json"), report);
  return report;
}

std::string noise_label_name(const noise::NoiseOptions& o) {
  return fmt::format("{}-{:.2f}-seed{}", noise::noise_type_name(o.type), o.ratio, o.seed);
}

std::string ensure_noisy_labels(const data::Dataset& ds, const noise::NoiseOptions& o) {
  const auto name = noise_label_name(o);
  auto json_path = ds.dir() / "labels" / (name + ".json");
  if (std::filesystem::exists(json_path) && std::filesystem::exists(data::noisy_label_path(ds.dir(), name))) {
    // Reuse only a file made with every parameter equal (variant, partners, q, sd included) from the
    // same true labels; otherwise it is rewritten.
    auto j = json::read_file(json_path);
    const auto& sp = ds.split("train");
    auto want = noise::NoiseResult::params_json(o, ds.meta().num_classes);
    bool same = j.value("split", "") == "train" &&
                j.value("true_labels_fingerprint", "") == data::labels_fingerprint(sp.labels());
    for (auto it = want.begin(); same && it != want.end(); ++it) same = j.contains(it.key()) && j[it.key()] == *it;
    if (same) return name;
    NE_LOG_INFO("[noise] labels/{}.json was made with other parameters or labels: rewriting it", name);
  }
  auto rep = write_noisy_labels(ds, o, name);
  NE_LOG_INFO("[noise] wrote labels/{}.npy: {} noise, ratio {}, realised {:.4f}", name, noise::noise_type_name(o.type),
              o.ratio, rep["realised_rate"].get<double>());
  return name;
}

}  // namespace ne::train
