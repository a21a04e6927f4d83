#pragma once
// The run config of `noiseerasar run` (configs/*.json), every key declared once in a `fields`
// list (common/config_fields.h) and parsed strictly: unknown keys and wrong types are
// ConfigErrors naming the file and suggesting the nearest key. The training sections (train,
// baseline, coteach, moe.train, baselines.sop) stay JSON here: they are TrainConfig overrides,
// checked key by key when merged onto the base config of their stage.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/kinds.h"
#include "data/per_modality.h"
#include "data/synth.h"
#include "noise/noise.h"
#include "train/baselines/npc/npc_run.h"
#include "train/methods/moe.h"
#include "train/select/selector.h"

namespace ne::train {

enum class BaselineKind { sop, npc };
enum class EnsembleChoice { fixed, val };  // the given weights only | also weights chosen on validation
// The method groups a run trains (a grid cell runs one): ce (the ce-joint stage), sop, npc (ce-joint
// + its NPC calibration), noiseerasar (co-teaching per modality, ensemble, selection, CM-MoE).
enum class RunMethod { ce, sop, npc, noiseerasar };
void to_json(nlohmann::json& j, BaselineKind k);
void from_json(const nlohmann::json& j, BaselineKind& k);
void to_json(nlohmann::json& j, EnsembleChoice k);
void from_json(const nlohmann::json& j, EnsembleChoice& k);
std::string to_string(BaselineKind k);
void to_json(nlohmann::json& j, RunMethod k);
void from_json(const nlohmann::json& j, RunMethod& k);

struct NpcSection {
  NpcConfig npc;       // epochs, min_steps, lr, prior_norm, beta, knn
  int batch_size = 0;  // > 0: train and test batch size of the NPC stage
  template <class S, class V>
  static void fields(S& s, V&& v) {
    NpcConfig::fields(s.npc, v), v("batch_size", s.batch_size);
  }
};

struct BaselinesSection {
  std::vector<BaselineKind> methods = {BaselineKind::sop, BaselineKind::npc};
  nlohmann::json sop = nlohmann::json::object();  // TrainConfig overrides of the SOP stage
  NpcSection npc;
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("methods", s.methods), v("sop", s.sop), v("npc", s.npc);
  }
};

struct SelectSection {
  double keep = -1;  // fraction per modality; < 0 = 1 - the label file's noise ratio
  bool per_class = false;  // keep that fraction of each noisy label's samples (SelectConfig::per_class)
  // what ranks the samples per modality (SelectConfig::criterion): the expert's loss (the
  // reference), the kNN label agreement in the pretrained embedding ("knn", needs "pretrain"), or
  // both ("loss+knn": the mean of the two percentile ranks)
  SelectCriterion criterion = SelectCriterion::loss;
  int min_votes = 1;  // the clean set: kept by at least this many modalities (SelectConfig::min_votes; 1: the union)
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("keep", s.keep), v("per_class", s.per_class), v("criterion", s.criterion), v("min_votes", s.min_votes);
  }
};

// Label-free pretraining of one encoder per modality (`pretrain`), shared by every run on the
// dataset: its identity is the dataset, modality, backbone, width, recipe and its own seed, never
// the labels, so every noise ratio, label file, method and --seed reuses it.
struct PretrainSection {
  nlohmann::json train = nlohmann::json::object();  // TrainConfig overrides on the recipe (train/pretrain/recipe.h)
  std::string out;                 // the shared folder of encoders; empty: <out>/pretrain
  std::uint64_t seed = 1;          // the pretraining's seed (--seed does not change it)
  bool coteach = true;             // the co-teaching pairs start from their modality's encoder
  bool baselines = true;           // ce+pretrain (and sop+pretrain when SOP runs): the same warm start, rows of their own
  int knn_k = 20;                  // neighbours of the kNN label agreement and noise-rate estimate
  // which kNN estimate is the run's (forget_rate_from_knn): "cooccurrence" or "dawid-skene"
  // (pretrain/encoder_eval.h); knn/report.json holds both
  std::string knn_estimator = "cooccurrence";
  // co-teaching's forget rate and the selector's keep fraction = the kNN noise-rate estimate
  // (mean over the modalities) instead of method.forget_rate's source
  bool forget_rate_from_knn = false;
  // co-teaching's per-batch pick ranks by the loss + coteach_knn x the kNN label term of the
  // modality's agreement file (method.small_loss_knn); 0: the loss alone
  double coteach_knn = 0.0;
  // the knn node also relabels the training split by leave-one-out label propagation in the
  // encoders' embeddings (select/label_propagation.h: the modalities' shares averaged; k and alpha
  // the pair of these lists with the largest leave-one-out agreement with the given labels) and
  // the row ce+pretrain+relabel trains ce, warm-started from the joint encoder, on those labels
  bool relabel = false;
  std::vector<int> relabel_k = {10, 20, 50};  // the propagation graph's neighbours
  std::vector<double> relabel_alpha = {0.5, 0.9, 0.99};
  double relabel_gamma = 3.0;
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("train", s.train), v("out", s.out), v("seed", s.seed), v("coteach", s.coteach), v("baselines", s.baselines),
        v("knn_k", s.knn_k), v("knn_estimator", s.knn_estimator), v("forget_rate_from_knn", s.forget_rate_from_knn),
        v("coteach_knn", s.coteach_knn),
        v("relabel", s.relabel), v("relabel_k", s.relabel_k), v("relabel_alpha", s.relabel_alpha),
        v("relabel_gamma", s.relabel_gamma);
  }
};

// The semi-supervised round (issue 29: use the samples the selection rejected): after the CM-MoE,
// the "pseudo" node labels each rejected training sample whose MoE softmax top probability is >=
// threshold with the MoE's class (pipeline/pseudo_labels.h); per modality a ce network
// ("semi-<modality>", the ce stage's config with `train` on top, warm-started from the modality's
// encoder when pretraining runs) learns from the clean set's given labels plus those; a second
// CM-MoE over them ("moe-semi", the moe section's recipe, on the clean set) is the row
// noiseerasar+semi and a candidate of the verdict. The validation hold-out and its labels stay the
// run's, so its accuracy there compares with the other methods'.
struct SemiSection {
  double threshold = 0.9;
  // also give a clean-set sample the MoE's class where its top probability is >= threshold (the
  // selection keeps some wrong labels); false: the clean set keeps its given labels
  bool refurbish = false;
  nlohmann::json train = nlohmann::json::object();  // TrainConfig overrides of the semi-<modality> stages
  // keys of the moe section that moe-semi takes instead (each replaces that key; e.g.
  // {"unfreeze_experts": false}: the semi experts kept as they were trained): semi_moe_section
  nlohmann::json moe = nlohmann::json::object();
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("threshold", s.threshold), v("refurbish", s.refurbish), v("train", s.train), v("moe", s.moe);
  }
};

struct MoeSection {
  nlohmann::json train = nlohmann::json::object();  // TrainConfig overrides of the MoE stage
  MoeConfig options;                                // unfreeze_experts, cache_experts, fuse, gate_*
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("train", s.train), MoeConfig::fields(s.options, v);
  }
};

struct EnsembleSection {
  // per modality of the run, in its order (absent: the reference's fixed weights of those modalities)
  std::vector<double> weights = {0.6, 0.6, 0.4};
  static double reference_weight(data::Modality m) { return m == data::Modality::motion ? 0.4 : 0.6; }
  EnsembleChoice choose = EnsembleChoice::fixed;
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("weights", s.weights), v("choose", s.choose);
  }
};

struct PipelineConfig {
  std::string description;  // free text
  std::string name = "run";
  std::string out = "runs";
  std::string dataset = "data/synth";
  std::optional<data::SynthOptions> synth;   // generate the dataset when it is missing
  std::optional<noise::NoiseOptions> noise;  // absent: clean labels
  nlohmann::json train = nlohmann::json::object();
  nlohmann::json baseline = nlohmann::json::object();  // the ce stage's overrides
  std::optional<BaselinesSection> baselines;           // absent: no SOP/NPC stages
  nlohmann::json coteach = nlohmann::json::object();   // the co-teaching stages' (and selection's) overrides
  // the streams: one or more of joint, bone, motion, in that order (data::check_streams); one
  // co-teaching stage each, the ensemble over them, the selection's union and the gate's experts
  std::vector<data::Modality> modalities = {data::kStreams.begin(), data::kStreams.end()};
  // empty: ce, the baselines listed in `baselines` (when present) and noiseerasar; otherwise
  // exactly these groups (sop/npc take their settings from `baselines` or its defaults)
  std::vector<RunMethod> methods;
  SelectSection select;
  std::optional<PretrainSection> pretrain;  // absent: no pretraining
  MoeSection moe;
  EnsembleSection ensemble;
  std::optional<SemiSection> semi;  // absent: no semi-supervised round
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("description", s.description), v("name", s.name), v("out", s.out), v("dataset", s.dataset), v("synth", s.synth),
        v("noise", s.noise), v("train", s.train), v("baseline", s.baseline), v("baselines", s.baselines),
        v("coteach", s.coteach), v("modalities", s.modalities), v("methods", s.methods), v("select", s.select), v("pretrain", s.pretrain), v("moe", s.moe),
        v("ensemble", s.ensemble), v("semi", s.semi);
  }

  // Strict parse of a run config file's content; `what` (the file) prefixes every error.
  static PipelineConfig from_json(const nlohmann::json& j, const std::string& what);
  nlohmann::json to_json() const;

  bool runs(RunMethod m) const;                // this run trains method group m
  std::vector<BaselineKind> baseline_methods() const;  // the SOP/NPC stages this run trains
  // moe-semi's section: the moe section with semi.moe's keys instead (semi set)
  MoeSection semi_moe_section(const std::string& what) const;
};

}  // namespace ne::train
