#include <algorithm>

#include "common/error.h"
#include "noise/noise.h"

namespace ne::noise {

nlohmann::json NoiseResult::params_json(const NoiseOptions& o, int num_classes) {
  nlohmann::json j;
  j["type"] = noise_type_name(o.type);
  j["ratio"] = o.ratio;
  j["seed"] = o.seed;
  if (o.type == NoiseType::symmetric) j["variant"] = o.variant;
  if (o.type == NoiseType::asymmetric) {
    j["partner_prob"] = o.partner_prob;
    j["partners"] = o.partners.empty() ? cyclic_partners(num_classes) : o.partners;
  }
  if (o.type == NoiseType::instance) j["instance_sd"] = o.instance_sd;
  return j;
}

nlohmann::json NoiseResult::to_json(const NoiseOptions& o) const {
  nlohmann::json j = params_json(o, static_cast<int>(transitions.size()));
  j["num_samples"] = labels.size();
  j["flipped"] = flipped;
  j["realised_rate"] = realised_rate;
  j["transitions"] = transitions;
  j["transitions_note"] = "transitions[true][noisy] = count";
  return j;
}

std::string format_report(const NoiseResult& r, const std::vector<std::string>& names) {
  const int K = static_cast<int>(r.transitions.size());
  std::string out = fmt::format("realised noise rate: {:.4f} ({} of {} labels changed)\n\n", r.realised_rate,
                                r.flipped, r.labels.size());
  out += "class  name                  samples  flipped   rate\n";
  for (int c = 0; c < K; ++c) {
    std::int64_t n = 0;
    for (auto v : r.transitions[c]) n += v;
    std::int64_t f = n - r.transitions[c][c];
    std::string nm = c < static_cast<int>(names.size()) ? names[c].substr(0, 20) : "";
    out += fmt::format("{:>5}  {:<20} {:>8} {:>8} {:>6.3f}\n", c, nm, n, f, n ? double(f) / n : 0.0);
  }
  out += "\ntransition matrix (rows: true class, columns: noisy label)\n      ";
  for (int c = 0; c < K; ++c) out += fmt::format("{:>6}", c);
  out += "\n";
  for (int c = 0; c < K; ++c) {
    out += fmt::format("{:>5} ", c);
    for (int d = 0; d < K; ++d) out += fmt::format("{:>6}", r.transitions[c][d]);
    out += "\n";
  }
  return out;
}

}  // namespace ne::noise
