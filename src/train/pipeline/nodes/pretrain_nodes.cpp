// The pretraining nodes: pretrain-<modality> (label-free MoCo pretraining of one encoder in the
// shared folder, methods/moco.h) and knn (the run's labels in those embeddings: each training
// sample's kNN label agreement and the kNN noise-rate estimate, select/knn_agreement.h).
#include <torch/torch.h>

#include <algorithm>
#include <cstdint>

#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/meta.h"
#include "train/engine/loaders.h"
#include "train/pretrain/encoder_eval.h"
#include "train/pretrain/knn_forget_rate.h"
#include "train/pretrain/recipe.h"
#include "train/pipeline/pretrain_folder.h"
#include "train/pipeline/stage_nodes.h"
#include "train/select/knn_agreement.h"
#include "train/select/label_propagation.h"

namespace ne::train {
namespace {

// FNV-1a, 64 bits: a stable short name for a pretraining's identity
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::filesystem::path shared_folder(const RunContext& ctx) {
  return ctx.pc.pretrain->out.empty() ? std::filesystem::path(ctx.pc.out) / "pretrain" : std::filesystem::path(ctx.pc.pretrain->out);
}

}  // namespace

TrainConfig pretrain_stage_config(const RunContext& ctx, data::Modality m) {
  const auto& sec = *ctx.pc.pretrain;
  TrainConfig c = pretrain_defaults();
  c.dataset = ctx.base.dataset;
  c.labels.clear();  // never the labels: one encoder serves every label file
  c.model = ctx.base.model;
  c.data = ctx.base.data;
  c.device = ctx.base.device;
  c.threads = ctx.base.threads;
  c.merge_json(sec.train, ctx.what + ": pretrain.train");
  c.val_fraction = 0;
  c.seed = sec.seed;
  c.modality = m;
  c.parallel_nets = ctx.base.parallel_nets;
  c.out = shared_folder(ctx).string();
  c.name = pretrain_folder_name(c);
  return c;
}

std::string pretrain_folder_name(const TrainConfig& c) {
  // dataset, modality and a hash of everything that changes the weights
  nlohmann::json id = c.to_json();
  for (const char* k : {"name", "out", "threads", "parallel_nets", "nan_policy"}) id.erase(k);
  // keys TrainConfig gained after these names were introduced stay out of the hash while they
  // hold their defaults, so an encoder keeps its folder (and every run that shares it) across
  // versions; a new key that can change the weights belongs on this list
  const nlohmann::json defaults = TrainConfig{}.to_json();
  for (const char* p : {"/method/small_loss_knn", "/method/knn_weight", "/method/knn_k", "/method/knn_estimator",
                        "/precision"}) {
    const nlohmann::json::json_pointer ptr(p);
    if (id.contains(ptr) && defaults.contains(ptr) && id.at(ptr) == defaults.at(ptr)) id.at(ptr.parent_pointer()).erase(ptr.back());
  }
  return fmt::format("{}-{}-{:08x}", std::filesystem::path(c.dataset).filename().string(), data::modality_name(c.modality),
                     fnv1a(id.dump()) & 0xffffffffu);
}

std::filesystem::path pretrained_encoder(const RunContext& ctx, data::Modality m) {
  const auto c = pretrain_stage_config(ctx, m);
  return std::filesystem::path(c.out) / c.name / "encoder.pt";
}

std::unique_ptr<StageNode> make_pretrain_node(const RunContext& ctx, data::Modality m) {
  TrainNodeSpec spec;
  spec.node = std::string("pretrain-") + data::modality_name(m);
  spec.rows = TrainNodeSpec::Rows::none;
  spec.wait_for_lock = true;
  spec.outputs = {"result.json", "encoder.pt"};
  return make_train_node(pretrain_stage_config(ctx, m), std::move(spec));
}

std::filesystem::path knn_agreement_file(const RunContext& ctx, data::Modality m) {
  return ctx.root / "knn" / (std::string("agreement_") + data::modality_name(m) + ".npy");
}

std::optional<double> knn_forget_rate(const RunContext& ctx) {
  const auto p = ctx.root / "knn" / "report.json";
  if (!std::filesystem::exists(p)) return std::nullopt;
  return knn_tau(json::read_file(p).at("estimate").at("value").get<double>());
}

bool forget_rate_from_knn(const RunContext& ctx, const ForgetRate& coteach_rate) {
  const auto k = coteach_rate.kind;
  NE_CHECK(k != ForgetRate::Kind::knn || ctx.pc.pretrain, ConfigError,
           "{}: coteach's method.forget_rate \"knn\" estimates the noise rate in the pretrained encoders' embeddings: "
           "add a \"pretrain\" section, or use \"confident\"", ctx.what);
  if (!ctx.pc.pretrain) return false;
  return ctx.pc.pretrain->forget_rate_from_knn || k == ForgetRate::Kind::knn ||
         (k == ForgetRate::Kind::estimate && ctx.pc.pretrain->coteach);
}

std::string relabel_label_name(const RunContext& ctx) {
  const auto& sec = *ctx.pc.pretrain;
  std::string id = fmt::format("{}|{}|{}|{}", ctx.labels, fmt::join(sec.relabel_k, ","), fmt::join(sec.relabel_alpha, ","),
                               sec.relabel_gamma);
  for (const auto m : ctx.pc.modalities) id += "|" + pretrain_stage_config(ctx, m).name;
  return fmt::format("{}-lp-{:08x}", ctx.labels.empty() ? std::string("clean") : ctx.labels, fnv1a(id) & 0xffffffffu);
}

std::filesystem::path relabel_label_file(const RunContext& ctx) {
  return data::noisy_label_path(std::filesystem::path(ctx.base.dataset), relabel_label_name(ctx));
}

namespace {

// The corrected labels (the averaged shares' argmax) as a label file beside the run's labels,
// rewritten only when they change (the ce+pretrain+relabel stage reruns when it is newer); the
// report's accuracy fields read the true labels, for the report only.
nlohmann::json write_relabelled(const RunContext& ctx, const std::vector<torch::Tensor>& embs,
                                const std::vector<std::int64_t>& given, const std::vector<std::int64_t>& truth,
                                double given_rate) {
  const auto& sec = *ctx.pc.pretrain;
  PropagationOptions base;
  base.gamma = sec.relabel_gamma;
  const auto choice = choose_propagation(embs, given, ctx.ds->meta().num_classes, sec.relabel_k, sec.relabel_alpha, base);
  const auto fixed = propagated_labels(choice.shares);
  std::int64_t changed = 0, wrong = 0, changed_right = 0;
  for (std::size_t i = 0; i < fixed.size(); ++i) {
    changed += fixed[i] != given[i];
    wrong += fixed[i] != truth[i];
    changed_right += fixed[i] != given[i] && fixed[i] == truth[i];
  }
  const double n = std::max<std::size_t>(1, fixed.size());
  nlohmann::json rep = {{"name", relabel_label_name(ctx)}, {"source_labels", ctx.labels}, {"split", "train"},
                        {"method", "label propagation on the kNN graph of the pretrained embeddings (Zhou et al. 2004), "
                                   "the modalities' shares averaged"},
                        {"k", choice.options.k}, {"alpha", choice.options.alpha}, {"gamma", sec.relabel_gamma},
                        {"tried", choice.tried},
                        {"chosen_by", "the largest leave-one-out agreement of the corrected with the given labels"},
                        {"changed", changed / n}, {"realised_rate", wrong / n},
                        {"changed_to_true", changed ? double(changed_right) / changed : 0.0},
                        {"true_labels_fingerprint", data::labels_fingerprint(truth)}};
  const auto path = relabel_label_file(ctx);
  bool same = std::filesystem::exists(path);
  if (same) {
    std::vector<std::int64_t> shape;
    same = npy::load<std::int64_t>(path, &shape) == fixed;
  }
  if (!same && ctx.process.writes()) {
    npy::save(path, fixed);
    json::write_file(path.parent_path() / (rep["name"].get<std::string>() + ".json"), rep);
  }
  NE_LOG_INFO("[knn] relabelled by label propagation (k {}, alpha {}): {} ({:.1f}% of the labels changed; {:.1f}% wrong "
              "against the true labels, the given ones {:.1f}%)", choice.options.k, choice.options.alpha, path.string(),
              100 * changed / n, 100 * wrong / n, 100 * given_rate);
  return rep;
}

class KnnNode : public StageNode {
 public:
  KnnNode(std::vector<std::string> pretrain) : StageNode("knn", std::move(pretrain), false) {}
  // Done when knn/report.json and the agreement files (and with relabel the label file) are there,
  // none older than an encoder or the run's label file, and the report was made with the run's
  // labels, k, estimator, modalities and relabel setting (the label file's name holds the
  // propagation's options): the propagation takes minutes, so `--only-stage` no longer redoes it.
  StageStatus status(const RunContext& ctx) const override {
    if (ctx.fresh_for(name())) return {StageStatus::start, "--fresh"};
    const auto rep = ctx.root / "knn" / "report.json";
    std::vector<std::filesystem::path> written = {rep}, inputs;
    for (const auto m : ctx.pc.modalities) written.push_back(knn_agreement_file(ctx, m)), inputs.push_back(pretrained_encoder(ctx, m));
    if (!ctx.labels.empty()) inputs.push_back(data::noisy_label_path(std::filesystem::path(ctx.base.dataset), ctx.labels));
    for (const auto& f : inputs)
      if (!std::filesystem::exists(f)) return {StageStatus::start, "after its inputs"};
    for (const auto& f : written)
      if (!std::filesystem::exists(f)) return {StageStatus::start, "not run yet"};
    const auto& sec = *ctx.pc.pretrain;
    // rewritten only when the corrected labels change, so it may be older than a retrained encoder
    if (sec.relabel && !std::filesystem::exists(relabel_label_file(ctx))) return {StageStatus::start, "not run yet"};
    for (const auto& in : inputs)
      for (const auto& out : written)
        if (std::filesystem::last_write_time(in) > std::filesystem::last_write_time(out))
          return {StageStatus::start, fmt::format("{} is newer", in.string()), true};
    const auto j = json::read_file(rep);
    bool same = j.value("labels", std::string("?")) == ctx.labels && j.value("k", -1) == sec.knn_k &&
                j.contains("estimate") && j["estimate"].value("estimator", std::string()) == sec.knn_estimator &&
                j.contains("relabel") == sec.relabel && j.contains("per_modality") &&
                j["per_modality"].size() == ctx.pc.modalities.size();
    for (const auto m : ctx.pc.modalities) same = same && j["per_modality"].contains(data::modality_name(m));
    if (!same) return {StageStatus::start, "its labels, k, estimator, modalities or relabel setting changed", true};
    return {StageStatus::done, ""};
  }
  StageResult run(RunContext& ctx, const StageResults&) override {
    if (status(ctx).kind == StageStatus::done) {
      NE_LOG_INFO("[run] stage knn: done already, skipped ({})", (ctx.root / "knn" / "report.json").string());
      StageResult r;
      r.result = json::read_file(ctx.root / "knn" / "report.json");
      r.summary["noise_rate_knn"] = r.result;
      return r;
    }
    return compute(ctx);
  }

 private:
  StageResult compute(RunContext& ctx) const {
    const auto& ds = *ctx.ds;
    const auto& split = ds.split("train");
    const auto given = training_labels(ds, ctx.labels);
    const auto& truth = split.labels();
    const auto& sec = *ctx.pc.pretrain;
    const int k = sec.knn_k;
    std::vector<torch::Tensor> embs;  // relabel: the modalities' embeddings of the training split
    nlohmann::json report = {{"labels", ctx.labels}, {"k", k}, {"per_modality", nlohmann::json::object()}};
    std::int64_t wrong = 0;
    for (std::size_t i = 0; i < given.size(); ++i) wrong += given[i] != truth[i];
    report["realised_noise_rate"] = given.empty() ? 0.0 : double(wrong) / given.size();
    double mean = 0, low = 0, high = 0, mean_ds = 0, mean_co = 0;
    fs::ensure_dir(ctx.root / "knn");
    for (const auto m : ctx.pc.modalities) {
      TrainConfig cfg = pretrain_stage_config(ctx, m);
      models::Classifier net{nullptr};
      auto features = encoder_features(pretrained_encoder(ctx, m), ds, cfg, false, net);
      const auto emb = split_embedding(features, ds, "train", cfg);
      const auto a = knn_agreement_of(emb, ds, cfg, given, k);
      if (sec.relabel) embs.push_back(emb);
      if (ctx.process.writes()) write_knn_agreement(knn_agreement_file(ctx, m), a.agreement);
      const auto& chosen = knn_estimate(a, sec.knn_estimator);
      auto e = knn_estimate_json(a, sec.knn_estimator);
      e["agreement_auc"] = separation_auc(a.agreement, given, truth);
      report["per_modality"][data::modality_name(m)] = e;
      const double n = ctx.pc.modalities.size();
      mean += chosen.value / n, low += chosen.low / n, high += chosen.high / n;
      mean_ds += a.noise_rate.value / n, mean_co += a.cooccurrence.value / n;
      NE_LOG_INFO("[knn] {}: noise-rate estimate {:.3f} [{:.3f}, {:.3f}] ({}; {} {:.3f}; realised {:.3f}); agreement "
                  "AUC clean vs mislabelled {:.3f}", data::modality_name(m), chosen.value, chosen.low, chosen.high,
                  sec.knn_estimator, knn_estimator_label(other_knn_estimator(sec.knn_estimator)),
                  knn_estimate(a, other_knn_estimator(sec.knn_estimator)).value,
                  report["realised_noise_rate"].get<double>(), e["agreement_auc"].get<double>());
    }
    report["estimate"] = {{"value", mean}, {"low", low}, {"high", high}, {"estimator", sec.knn_estimator},
                          {"method", fmt::format("mean over the modalities of the {} kNN estimate", knn_estimator_label(sec.knn_estimator))},
                          {"dawid_skene", mean_ds}, {"cooccurrence", mean_co}};
    if (sec.relabel)
      report["relabel"] = write_relabelled(ctx, embs, given, truth, report["realised_noise_rate"].get<double>());
    if (ctx.process.writes()) json::write_file(ctx.root / "knn" / "report.json", report);
    ctx.process.parallel->barrier();  // the others read rank 0's agreement files
    StageResult r;
    r.result = report;
    r.summary["noise_rate_knn"] = report;
    return r;
  }

};

}  // namespace

std::unique_ptr<StageNode> make_knn_node(const RunContext&, std::vector<std::string> pretrain_nodes) {
  return std::make_unique<KnnNode>(std::move(pretrain_nodes));
}

}  // namespace ne::train
