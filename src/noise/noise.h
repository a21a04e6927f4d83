#pragma once
// Label-noise injection into training labels. Test labels are never passed here.
//   symmetric  (default variant "exact", the NoiseEraSAR reference): exactly floor(r*N) samples,
//              chosen uniformly without replacement, each relabelled uniformly to one of the
//              K-1 other classes. Variant "uniform-all": each sample independently with
//              probability r*K/(K-1) draws a label uniformly from all K classes (expected flip r).
//   asymmetric exactly floor(r*N) samples flipped; a flipped sample of class c goes to partner(c)
//              with probability q, otherwise uniformly to one of the other K-2 classes.
//   instance   instance-dependent (Xia et al. 2020, as NPC's "idnx"): per-sample flip rate
//              q_i ~ N(r, sd) truncated to [0, 1]; W ~ N(0,1) of shape (K, D, K); logits =
//              f_i . W[y_i] / sqrt(D) over z-scored features f_i, logit y_i = -inf;
//              p = q_i * softmax(logits) + (1 - q_i) * onehot(y_i); the new label is drawn from p.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::noise {

enum class NoiseType { symmetric, asymmetric, instance };
NoiseType parse_noise_type(const std::string& s);  // throws ConfigError listing the valid names
const char* noise_type_name(NoiseType t);
void to_json(nlohmann::json& j, NoiseType t);
void from_json(const nlohmann::json& j, NoiseType& t);

struct NoiseOptions {
  NoiseType type = NoiseType::symmetric;
  double ratio = 0.5;
  std::uint64_t seed = 1;
  std::string variant = "exact";   // symmetric: exact | uniform-all
  double partner_prob = 0.6;       // asymmetric q
  std::vector<int> partners;       // asymmetric partner(c); empty = cyclic next class
  double instance_sd = 0.1;        // instance: sd of the per-sample flip rate
  void validate(int num_classes) const;
  // the keys a run config's "noise" section sets (common/config_fields.h)
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("type", s.type), v("ratio", s.ratio), v("seed", s.seed), v("variant", s.variant),
        v("partner_prob", s.partner_prob), v("instance_sd", s.instance_sd);
  }
};

struct NoiseResult {
  std::vector<std::int64_t> labels;                    // noisy labels
  std::vector<std::vector<std::int64_t>> transitions;  // [true][noisy] counts
  std::int64_t flipped = 0;
  double realised_rate = 0.0;
  nlohmann::json to_json(const NoiseOptions& o) const;  // the report written beside labels/<name>.npy
  // The generating parameters only (type, ratio, seed and the type's own knobs).
  static nlohmann::json params_json(const NoiseOptions& o, int num_classes);
};

// features: row-major (N, D), only used by the instance type.
NoiseResult inject(const std::vector<std::int64_t>& labels, int num_classes, const NoiseOptions& o,
                   const std::vector<float>* features = nullptr, int feature_dim = 0);

NoiseResult inject_symmetric(const std::vector<std::int64_t>& y, int K, double ratio, std::uint64_t seed,
                             const std::string& variant);
NoiseResult inject_asymmetric(const std::vector<std::int64_t>& y, int K, double ratio, double q,
                              const std::vector<int>& partners, std::uint64_t seed);
NoiseResult inject_instance(const std::vector<std::int64_t>& y, int K, double ratio, double sd,
                            const std::vector<float>& features, int D, std::uint64_t seed);

// Partner classes: the cyclic next class, or per class the most-confused other class of a
// confusion matrix [true][pred] (ties to the lowest index; a class never confused keeps the cyclic
// next class).
std::vector<int> cyclic_partners(int K);
std::vector<int> partners_from_confusion(const std::vector<std::vector<std::int64_t>>& confusion);

// Counts [true][noisy] and the flip rate from two label vectors.
NoiseResult summarise(const std::vector<std::int64_t>& truth, const std::vector<std::int64_t>& noisy, int K);
// Human-readable report: realised rate overall and per class, and the transition matrix.
std::string format_report(const NoiseResult& r, const std::vector<std::string>& class_names);

}  // namespace ne::noise
