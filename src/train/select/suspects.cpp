#include <torch/torch.h>

#include "train/select/suspects.h"

#include <algorithm>
#include <fstream>
#include <numeric>
#include <sstream>

#include "common/error.h"
#include "common/text_escape.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "data/per_modality.h"
#include "models/checkpoint_io.h"
#include "train/config.h"
#include "train/engine/device.h"
#include "train/engine/evaluator.h"
#include "train/engine/loaders.h"
#include "train/select/knn_agreement.h"
#include "train/select/noise_rate.h"

namespace ne::train {
namespace {

struct Expert {
  std::filesystem::path ckpt;
  TrainConfig cfg;
};

// A pipeline run (coteach-* stages) or a single training run (expert.pt beside config.json).
std::vector<Expert> find_experts(const std::filesystem::path& dir) {
  std::vector<Expert> out;
  auto add = [&](const std::filesystem::path& d) {
    Expert e;
    e.ckpt = d / "expert.pt";
    const auto cfg = d / "config.json";
    NE_CHECK(std::filesystem::exists(cfg), DataError, "{}: no config.json beside the expert", d.string());
    e.cfg.merge_json(json::read_file(cfg), cfg.string());
    out.push_back(std::move(e));
  };
  for (const auto m : data::kStreams) {
    const auto stage = dir / (std::string("coteach-") + data::modality_name(m));
    if (std::filesystem::exists(stage / "expert.pt")) add(stage);
  }
  if (out.empty() && std::filesystem::exists(dir / "expert.pt")) add(dir);
  NE_CHECK(!out.empty(), DataError,
           "{}: neither a pipeline run (coteach-*/expert.pt) nor a training run (expert.pt): nothing to score",
           dir.string());
  for (auto& e : out)
    NE_CHECK(e.cfg.dataset == out[0].cfg.dataset && e.cfg.labels == out[0].cfg.labels, DataError,
             "{}: the experts were trained on different datasets or label files", dir.string());
  return out;
}

// Up to 6 evenly spaced valid frames of person 1, joints (x, y), for suspects_keyframes.json.
nlohmann::json keyframes(const data::Split& sp, std::int64_t i, const data::DatasetMeta& meta) {
  const auto& shape = sp.array().shape();  // (N, C, T, V, M)
  const std::int64_t C = shape[1], T = shape[2], V = shape[3], M = shape[4];
  std::vector<float> x(sp.sample_floats());
  sp.copy_sample(i, x.data());
  const std::int64_t valid = std::max<std::int64_t>(1, std::min<std::int64_t>(T, sp.frames().empty() ? T : sp.frames()[i]));
  auto at = [&](std::int64_t c, std::int64_t t, std::int64_t v) { return x[((c * T + t) * V + v) * M]; };
  nlohmann::json frames = nlohmann::json::array();
  const int n = static_cast<int>(std::min<std::int64_t>(6, valid));
  for (int f = 0; f < n; ++f) {
    const std::int64_t t = n == 1 ? 0 : f * (valid - 1) / (n - 1);
    nlohmann::json joints = nlohmann::json::array();
    for (std::int64_t v = 0; v < V; ++v) joints.push_back({at(0, t, v), C > 1 ? at(1, t, v) : 0.0f});
    frames.push_back({{"t", t}, {"joints", joints}});
  }
  nlohmann::json edges = nlohmann::json::array();
  for (auto [a, b] : meta.layout.inward) edges.push_back({a, b});
  return {{"frames", frames}, {"edges", edges}};
}

}  // namespace

SuspectRanking rank_suspects(const std::vector<float>& probs, const std::vector<std::int64_t>& given, int K) {
  const auto N = static_cast<std::int64_t>(given.size());
  const auto cj = confident_joint(probs, given, K);
  SuspectRanking r;
  r.thresholds = cj.thresholds;
  r.proposed.assign(N, 0);
  r.flagged.assign(N, false);
  for (std::int64_t i = 0; i < N; ++i) {
    r.proposed[i] = cj.confident[i] < 0 ? given[i] : cj.confident[i];
    r.flagged[i] = cj.confident[i] >= 0 && cj.confident[i] != given[i];
  }
  r.order.resize(N);
  std::iota(r.order.begin(), r.order.end(), 0);
  std::stable_sort(r.order.begin(), r.order.end(), [&](std::int64_t a, std::int64_t b) {
    if (r.flagged[a] != r.flagged[b]) return static_cast<bool>(r.flagged[a]);
    return probs[a * K + given[a]] < probs[b * K + given[b]];
  });
  return r;
}

namespace {

// The experts' mean class probabilities over every training sample, un-augmented (N x K, row-major).
std::vector<float> score_training_set(const std::vector<Expert>& experts, const data::Dataset& ds,
                                      const std::vector<std::int64_t>& given, const SuspectsOptions& o,
                                      nlohmann::json& used) {
  const auto& sp = ds.split("train");
  const int K = ds.meta().num_classes;
  const auto N = sp.size();
  const auto device = parse_device(o.device);
  torch::Tensor mean_p = torch::zeros({N, K}, torch::kFloat);
  used = nlohmann::json::array();
  SingleProcess one;  // the suspects command runs in one process
  for (const auto& e : experts) {
    auto [spec, net] = models::load_classifier(e.ckpt, device);
    NE_CHECK(spec.num_classes == K, ConfigError, "{} has {} classes, the dataset {}", e.ckpt.string(), spec.num_classes, K);
    net->train(false);
    TrainConfig c = e.cfg;
    c.test_batch_size = o.batch_size;
    data::Loader l(sp, ds.meta().layout, loader_options(c, false, {c.modality}), given);
    NE_LOG_INFO("[suspects] scoring {} training samples with {} ({})", N, e.ckpt.string(), data::modality_name(c.modality));
    auto res = evaluate(one, l, [&](const data::Batch& b) { return net->forward(b.x[0].to(device)); }, K, false);
    auto p = torch::softmax(res.scores.to(torch::kFloat), 1);
    mean_p.index_add_(0, res.index, p / static_cast<double>(experts.size()));
    used.push_back({{"expert", e.ckpt.string()}, {"modality", data::modality_name(c.modality)}});
  }
  mean_p = mean_p.contiguous();
  return std::vector<float>(mean_p.data_ptr<float>(), mean_p.data_ptr<float>() + N * K);
}

// The label-free evidence of a pipeline run with pretraining: the mean over modalities of each
// sample's kNN label agreement (<run>/knn/agreement_<modality>.npy; empty when there is none).
std::vector<float> knn_evidence(const std::filesystem::path& run_dir, std::int64_t N, nlohmann::json& files) {
  std::vector<float> mean;
  files = nlohmann::json::array();
  for (const auto m : data::kStreams) {
    const auto p = run_dir / "knn" / (std::string("agreement_") + data::modality_name(m) + ".npy");
    if (!std::filesystem::exists(p)) continue;
    const auto a = npy::load<float>(p);
    NE_CHECK(static_cast<std::int64_t>(a.size()) == N, DataError, "{}: {} rows for a training split of {}", p.string(),
             a.size(), N);
    if (mean.empty()) mean.assign(N, 0.f);
    for (std::int64_t i = 0; i < N; ++i) mean[i] += a[i];
    files.push_back(p.string());
  }
  for (auto& v : mean) v /= static_cast<float>(files.size());
  return mean;
}

struct Ctx {
  const SuspectsOptions& o;
  const data::Dataset& ds;
  const std::vector<std::int64_t>& given;
  const std::vector<float>& probs;
  const SuspectRanking& rk;
  const std::vector<float>& knn;  // empty: no kNN evidence
  int K;
  std::string cname(std::int64_t c) const {
    const auto& cls = ds.meta().class_names;
    return c >= 0 && c < static_cast<std::int64_t>(cls.size()) ? cls[c] : std::to_string(c);
  }
};

void write_csv(const Ctx& x) {
  const auto& names = x.ds.split("train").names();
  std::ostringstream csv;
  csv << "rank,index,name,given_label,proposed_label,confidence,p_proposed,flagged,given_class,proposed_class,"
         "knn_agreement\n";
  for (std::size_t r = 0; r < x.rk.order.size(); ++r) {
    const auto i = x.rk.order[r];
    csv << r + 1 << ',' << i << ',' << text::csv_field(names.empty() ? "" : names[i]) << ',' << x.given[i] << ','
        << x.rk.proposed[i] << ',' << fmt::format("{:.4f}", 1.0 - x.probs[i * x.K + x.given[i]]) << ','
        << fmt::format("{:.4f}", x.probs[i * x.K + x.rk.proposed[i]]) << ',' << (x.rk.flagged[i] ? 1 : 0) << ','
        << text::csv_field(x.cname(x.given[i])) << ',' << text::csv_field(x.cname(x.rk.proposed[i])) << ','
        << (x.knn.empty() ? std::string() : fmt::format("{:.4f}", x.knn[i])) << '\n';
  }
  fs::write_text_atomic(x.o.run_dir / "suspects.csv", csv.str());
}

// Against the true labels (known when the noise was injected): precision@k, recall, proposals.
nlohmann::json truth_report(const Ctx& x, std::int64_t flagged) {
  const auto& truth = x.ds.split("train").labels();
  const auto N = static_cast<std::int64_t>(x.given.size());
  std::int64_t wrong = 0;
  for (std::int64_t i = 0; i < N; ++i) wrong += x.given[i] != truth[i];
  auto precision_at = [&](std::int64_t k) {
    std::int64_t hit = 0;
    k = std::min<std::int64_t>(k, N);
    for (std::int64_t r = 0; r < k; ++r) hit += x.given[x.rk.order[r]] != truth[x.rk.order[r]];
    return k > 0 ? double(hit) / k : 0.0;
  };
  std::int64_t flagged_wrong = 0, proposed_right = 0;
  for (std::int64_t i = 0; i < N; ++i)
    if (x.rk.flagged[i]) flagged_wrong += x.given[i] != truth[i], proposed_right += x.rk.proposed[i] == truth[i];
  nlohmann::json pk = nlohmann::json::object();
  for (std::int64_t k : {10, 50, 100, 500})
    if (k <= N) pk[std::to_string(k)] = precision_at(k);
  nlohmann::json t = {{"mislabelled", wrong},
                      {"base_rate", double(wrong) / N},
                      {"precision_at_k", pk},
                      {"precision_flagged", flagged ? double(flagged_wrong) / flagged : 0.0},
                      {"recall_flagged", wrong ? double(flagged_wrong) / wrong : 0.0},
                      {"proposed_accuracy_flagged", flagged ? double(proposed_right) / flagged : 0.0},
                      {"note", "the dataset's own labels, known here because the noise was injected; never used above"}};
  std::vector<float> self(N);
  for (std::int64_t i = 0; i < N; ++i) self[i] = x.probs[i * x.K + x.given[i]];
  t["auc_p_given"] = separation_auc(self, x.given, truth);
  if (!x.knn.empty()) t["auc_knn_agreement"] = separation_auc(x.knn, x.given, truth);
  NE_LOG_INFO("[suspects] {} of {} flagged; against the known truth: precision {:.3f} (base rate {:.3f}), recall {:.3f}, "
              "proposed labels right {:.3f}",
              flagged, N, t["precision_flagged"].get<double>(), double(wrong) / N, t["recall_flagged"].get<double>(),
              t["proposed_accuracy_flagged"].get<double>());
  return t;
}

nlohmann::json write_relabelled(const Ctx& x, const std::string& from_labels) {
  const auto& truth = x.ds.split("train").labels();
  const auto N = static_cast<std::int64_t>(x.given.size());
  std::vector<std::int64_t> relabelled = x.given;
  std::int64_t changed = 0;
  for (std::int64_t i = 0; i < N; ++i)
    if (x.rk.flagged[i] && x.probs[i * x.K + x.rk.proposed[i]] >= x.o.relabel_threshold)
      relabelled[i] = x.rk.proposed[i], ++changed;
  const auto path = data::noisy_label_path(x.ds.dir(), x.o.write_labels);
  std::int64_t differ = 0;
  for (std::int64_t i = 0; i < N; ++i) differ += relabelled[i] != truth[i];
  nlohmann::json lj = {{"type", "relabelled"},
                       {"from_labels", from_labels},
                       {"run", x.o.run_dir.string()},
                       {"threshold", x.o.relabel_threshold},
                       {"changed", changed},
                       {"ratio", double(differ) / N},
                       {"realised_rate", double(differ) / N},
                       {"split", "train"},
                       {"name", x.o.write_labels},
                       {"true_labels_fingerprint", data::labels_fingerprint(truth)}};
  npy::save(path, relabelled);
  json::write_file(path.parent_path() / (x.o.write_labels + ".json"), lj);
  NE_LOG_INFO("[suspects] wrote {} ({} labels changed; train with --labels {})", path.string(), changed, x.o.write_labels);
  return lj;
}

// The top-k's keyframes (suspects_keyframes.json, for tools/draw_suspects.py) and suspects.html.
void write_page(const Ctx& x, std::int64_t flagged) {
  const auto& sp = x.ds.split("train");
  const auto& names = sp.names();
  const auto N = sp.size();
  nlohmann::json kf = nlohmann::json::array();
  const auto top = std::min<std::int64_t>(x.o.top_k, N);
  for (std::int64_t r = 0; r < top; ++r) {
    const auto i = x.rk.order[r];
    auto k = keyframes(sp, i, x.ds.meta());
    k["rank"] = r + 1;
    k["index"] = i;
    k["name"] = names.empty() ? "" : names[i];
    k["given"] = x.cname(x.given[i]);
    k["proposed"] = x.cname(x.rk.proposed[i]);
    k["confidence"] = 1.0 - x.probs[i * x.K + x.given[i]];
    k["image"] = fmt::format("suspects/suspect_{:04d}.png", r + 1);
    kf.push_back(k);
  }
  json::write_file(x.o.run_dir / "suspects_keyframes.json", kf);
  std::ostringstream h;
  h << "<!doctype html><html><head><meta charset=\"utf-8\"><title>noiseerasar suspects</title>"
       "<style>body{font-family:sans-serif;margin:2em}td,th{padding:4px 8px;border-bottom:1px solid #ddd}"
       "img{height:90px}</style></head><body><h1>Training samples whose label is most likely wrong</h1><p>"
    << text::html_escape(x.o.run_dir.string()) << ": " << flagged << " of " << N
    << " training samples flagged. The full ranking is in suspects.csv.</p><table><tr><th>rank</th><th>index</th>"
       "<th>name</th><th>given</th><th>proposed</th><th>1 - p(given)</th><th>keyframes</th></tr>";
  for (const auto& k : kf)
    h << "<tr><td>" << k["rank"].get<int>() << "</td><td>" << k["index"].get<std::int64_t>() << "</td><td>"
      << text::html_escape(k["name"].get<std::string>()) << "</td><td>" << text::html_escape(k["given"].get<std::string>())
      << "</td><td><b>" << text::html_escape(k["proposed"].get<std::string>()) << "</b></td><td>"
      << fmt::format("{:.3f}", k["confidence"].get<double>()) << "</td><td><img src=\""
      << k["image"].get<std::string>() << "\" alt=\"(drawn by tools/draw_suspects.py)\"></td></tr>";
  h << "</table></body></html>\n";
  fs::write_text_atomic(x.o.run_dir / "suspects.html", h.str());
}

}  // namespace

nlohmann::json find_suspects(const SuspectsOptions& o) {
  const auto experts = find_experts(o.run_dir);
  const auto& base = experts[0].cfg;
  data::Dataset ds(base.dataset);
  const auto& sp = ds.split("train");
  const int K = ds.meta().num_classes;
  const auto N = sp.size();
  const auto given = training_labels(ds, base.labels);
  nlohmann::json used, knn_files;
  const auto probs = score_training_set(experts, ds, given, o, used);
  const auto rk = rank_suspects(probs, given, K);
  const auto knn = knn_evidence(o.run_dir, N, knn_files);
  const Ctx x{o, ds, given, probs, rk, knn, K};
  std::int64_t flagged = 0;
  for (bool f : rk.flagged) flagged += f;
  write_csv(x);
  nlohmann::json report = {{"run", o.run_dir.string()}, {"dataset", ds.meta().name}, {"labels", base.labels},
                           {"experts", used},          {"samples", N},             {"flagged", flagged},
                           {"thresholds", rk.thresholds},
                           {"noise_rate_estimate", estimate_noise_rate_confident(probs, given, K, 1, 200).to_json()},
                           {"method", "confident learning (confident joint, per-class mean self-confidence thresholds) "
                                      "on the experts' mean probabilities; ranked by p_given"}};
  if (!knn.empty()) report["knn_evidence"] = {{"files", knn_files}, {"column", "knn_agreement (mean over the files)"}};
  if (sp.labels() != given)  // injected noise: the dataset's labels are the truth
    report["truth"] = truth_report(x, flagged);
  else
    NE_LOG_INFO("[suspects] {} of {} training samples flagged", flagged, N);
  if (!o.write_labels.empty()) report["write_labels"] = write_relabelled(x, base.labels);
  write_page(x, flagged);
  json::write_file(o.run_dir / "suspects.json", report);
  return report;
}

}  // namespace ne::train
