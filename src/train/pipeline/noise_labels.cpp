#include "train/pipeline/noise_labels.h"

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

std::vector<int> read_partner_map(const std::string& path, int K) {
  auto j = json::read_file(path);
  auto partner = [&](const json::Json& v, const std::string& where) {
    NE_CHECK(v.is_number_integer(), ConfigError, "{}: partner of {} must be an integer class index, got {}", path,
             where, v.dump());
    const int q = v.get<int>();
    NE_CHECK(q >= 0 && q < K, ConfigError, "{}: partner {} of {} out of range [0, {})", path, q, where, K);
    return q;
  };
  std::vector<int> p;
  if (j.is_array()) {
    NE_CHECK(static_cast<int>(j.size()) == K, ConfigError, "{}: {} partners for {} classes", path, j.size(), K);
    for (int c = 0; c < K; ++c) p.push_back(partner(j[c], fmt::format("class {}", c)));
  } else {
    NE_CHECK(j.is_object(), ConfigError, "{}: expected a list or an object {{\"class\": partner}}", path);
    p = noise::cyclic_partners(K);
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& key = it.key();
      NE_CHECK(!key.empty() && key.size() < 10 && key.find_first_not_of("0123456789") == std::string::npos,
               ConfigError, "{}: key \"{}\" is not a 0-based class index", path, key);
      const int c = std::stoi(key);
      NE_CHECK(c < K, ConfigError, "{}: class {} out of range [0, {})", path, c, K);
      p[c] = partner(it.value(), fmt::format("class {}", c));
    }
  }
  for (int c = 0; c < K; ++c) NE_CHECK(p[c] != c, ConfigError, "{}: class {} is its own partner", path, c);
  return p;
}

std::vector<int> partners_from_scores(const std::string& path, const data::Dataset& ds, const std::string& split) {
  std::vector<std::int64_t> shape;
  auto scores = npy::load<float>(path, &shape);
  const auto& sp = ds.split(split);
  const int K = ds.meta().num_classes;
  NE_CHECK(shape.size() == 2 && shape[0] == sp.size() && shape[1] == K, DataError,
           "{}: scores must have shape ({}, {}) to match split '{}'", path, sp.size(), K, split);
  std::vector<std::vector<std::int64_t>> cm(K, std::vector<std::int64_t>(K, 0));
  for (std::int64_t i = 0; i < sp.size(); ++i) {
    const float* row = scores.data() + i * K;
    cm[sp.labels()[i]][std::max_element(row, row + K) - row]++;
  }
  return noise::partners_from_confusion(cm);
}

}  // namespace ne::train
