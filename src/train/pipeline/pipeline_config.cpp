#include "train/pipeline/pipeline_config.h"

#include "common/config_fields.h"
#include "common/error.h"
#include "data/per_modality.h"

#include <algorithm>
#include <cmath>

namespace ne::config {
template <>
struct EnumNames<train::BaselineKind> {
  static constexpr const char* what = "baseline method";
  static constexpr std::pair<train::BaselineKind, const char*> all[] = {{train::BaselineKind::sop, "sop"},
                                                                       {train::BaselineKind::npc, "npc"}};
};
template <>
struct EnumNames<train::EnsembleChoice> {
  static constexpr const char* what = "ensemble.choose";
  static constexpr std::pair<train::EnsembleChoice, const char*> all[] = {{train::EnsembleChoice::fixed, "fixed"},
                                                                         {train::EnsembleChoice::val, "val"}};
};
template <>
struct EnumNames<train::RunMethod> {
  static constexpr const char* what = "run method";
  static constexpr std::pair<train::RunMethod, const char*> all[] = {{train::RunMethod::ce, "ce"},
                                                                    {train::RunMethod::sop, "sop"},
                                                                    {train::RunMethod::npc, "npc"},
                                                                    {train::RunMethod::noiseerasar, "noiseerasar"}};
};
}  // namespace ne::config

namespace ne::train {

void to_json(nlohmann::json& j, BaselineKind k) { j = config::enum_name(k); }
void from_json(const nlohmann::json& j, BaselineKind& k) { k = config::enum_parse<BaselineKind>(j.get<std::string>()); }
void to_json(nlohmann::json& j, EnsembleChoice k) { j = config::enum_name(k); }
void from_json(const nlohmann::json& j, EnsembleChoice& k) { k = config::enum_parse<EnsembleChoice>(j.get<std::string>()); }
std::string to_string(BaselineKind k) { return config::enum_name(k); }
void to_json(nlohmann::json& j, RunMethod k) { j = config::enum_name(k); }
void from_json(const nlohmann::json& j, RunMethod& k) { k = config::enum_parse<RunMethod>(j.get<std::string>()); }

bool PipelineConfig::runs(RunMethod m) const {
  if (methods.empty()) {
    if (m == RunMethod::ce || m == RunMethod::noiseerasar) return true;
    const auto b = baseline_methods();
    return std::find(b.begin(), b.end(), m == RunMethod::sop ? BaselineKind::sop : BaselineKind::npc) != b.end();
  }
  if (m == RunMethod::ce && runs(RunMethod::npc)) return true;  // NPC calibrates the ce classifier
  return std::find(methods.begin(), methods.end(), m) != methods.end();
}

MoeSection PipelineConfig::semi_moe_section(const std::string& what) const {
  NE_CHECK(semi.has_value(), Error, "{}: moe-semi without a semi section", what);
  auto m = moe;
  config::merge_section(m, semi->moe, what + ": semi.moe");
  return m;
}

std::vector<BaselineKind> PipelineConfig::baseline_methods() const {
  if (methods.empty()) return baselines ? baselines->methods : std::vector<BaselineKind>{};
  std::vector<BaselineKind> out;
  for (auto m : methods)
    if (m == RunMethod::sop) out.push_back(BaselineKind::sop);
    else if (m == RunMethod::npc) out.push_back(BaselineKind::npc);
  return out;
}

namespace {
void check_relabel(const PretrainSection& p, const std::string& what) {
  NE_CHECK(!p.relabel_k.empty() && !p.relabel_alpha.empty(), ConfigError,
           "{}: pretrain.relabel_k and pretrain.relabel_alpha list the settings to try: neither may be empty", what);
  for (int k : p.relabel_k) NE_CHECK(k >= 1, ConfigError, "{}: pretrain.relabel_k must be >= 1, got {}", what, k);
  for (double a : p.relabel_alpha)
    NE_CHECK(a > 0 && a < 1, ConfigError, "{}: pretrain.relabel_alpha must be in (0, 1), got {}", what, a);
  NE_CHECK(std::isfinite(p.relabel_gamma) && p.relabel_gamma > 0, ConfigError,
           "{}: pretrain.relabel_gamma must be > 0, got {}", what, p.relabel_gamma);
}
}  // namespace

PipelineConfig PipelineConfig::from_json(const nlohmann::json& j, const std::string& what) {
  PipelineConfig c;
  config::merge_section(c, j, what);
  if (c.synth && !(j["synth"].contains("max_length")))  // default: the whole stored length
    c.synth->max_length = std::min(c.synth->max_length, c.synth->max_frames);
  data::check_streams(c.modalities, what);
  if (!(j.contains("ensemble") && j.at("ensemble").contains("weights"))) {  // the reference weights of these streams
    c.ensemble.weights.clear();
    for (const auto m : c.modalities) c.ensemble.weights.push_back(EnsembleSection::reference_weight(m));
  }
  NE_CHECK(!(c.pretrain && c.pretrain->baselines && (c.runs(RunMethod::ce) || c.runs(RunMethod::sop))) ||
               std::find(c.modalities.begin(), c.modalities.end(), data::Modality::joint) != c.modalities.end(),
           ConfigError, "{}: pretrain.baselines warm-starts ce-joint and sop-joint from pretrain-joint: modalities must "
           "include joint", what);
  NE_CHECK(c.select.keep < 0 || (c.select.keep > 0 && c.select.keep <= 1), ConfigError,
           "{}: select.keep must be in (0, 1] (or absent: 1 - the noise ratio), got {}", what, c.select.keep);
  NE_CHECK(!c.noise || (c.noise->ratio >= 0 && c.noise->ratio < 1), ConfigError, "{}: noise.ratio must be in [0, 1), got {}",
           what, c.noise->ratio);
  NE_CHECK(c.select.min_votes >= 1 && c.select.min_votes <= static_cast<int>(c.modalities.size()), ConfigError,
           "{}: select.min_votes must be in [1, {}] (the number of modalities), got {}", what, c.modalities.size(),
           c.select.min_votes);
  NE_CHECK(c.select.criterion == SelectCriterion::loss || c.pretrain.has_value(), ConfigError,
           "{}: select.criterion \"{}\" ranks by the kNN agreement in pretrained embeddings: add a \"pretrain\" section",
           what, to_string(c.select.criterion));
  NE_CHECK(!c.pretrain || c.pretrain->knn_k >= 1, ConfigError, "{}: pretrain.knn_k must be >= 1, got {}", what,
           c.pretrain->knn_k);
  NE_CHECK(!c.pretrain || c.pretrain->knn_estimator == "cooccurrence" || c.pretrain->knn_estimator == "dawid-skene",
           ConfigError, "{}: pretrain.knn_estimator must be \"cooccurrence\" or \"dawid-skene\", got \"{}\"", what,
           c.pretrain->knn_estimator);
  NE_CHECK(!c.pretrain || (std::isfinite(c.pretrain->coteach_knn) && c.pretrain->coteach_knn >= 0), ConfigError,
           "{}: pretrain.coteach_knn must be >= 0 (0: the loss alone), got {}", what, c.pretrain->coteach_knn);
  if (c.pretrain) check_relabel(*c.pretrain, what);
  NE_CHECK(!c.semi || (c.semi->threshold >= 0 && c.semi->threshold <= 1), ConfigError,
           "{}: semi.threshold must be in [0, 1], got {}", what, c.semi->threshold);
  NE_CHECK(!c.semi || c.runs(RunMethod::noiseerasar), ConfigError,
           "{}: semi pseudo-labels the samples NoiseEraSAR's selection rejects: methods must include noiseerasar", what);
  if (c.semi) c.semi_moe_section(what);  // semi.moe's keys are the moe section's
  NE_CHECK(c.ensemble.weights.size() == c.modalities.size(), ConfigError,
           "{}: ensemble.weights needs one weight per modality ({}), got {}", what, c.modalities.size(),
           c.ensemble.weights.size());
  return c;
}

nlohmann::json PipelineConfig::to_json() const { return config::section_to_json(*this); }

}  // namespace ne::train
