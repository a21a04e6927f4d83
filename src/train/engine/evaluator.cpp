#include <torch/torch.h>

#include "train/engine/evaluator.h"

#include "common/error.h"
#include "common/fs.h"
#include "common/npy.h"
#include "train/engine/shard_scoring.h"

namespace ne::train {

nlohmann::json EvalResult::to_json() const {
  return {{"top1", top1}, {"top5", top5}, {"per_class", per_class}, {"samples", index.defined() ? index.size(0) : 0}};
}

EvalResult score_tensor_metrics(const torch::Tensor& scores, const torch::Tensor& labels, int K) {
  EvalResult r;
  r.scores = scores;
  r.labels = labels;
  const auto N = scores.size(0);
  r.confusion.assign(K, std::vector<std::int64_t>(K, 0));
  if (N == 0) {
    r.per_class.assign(K, 0.0);
    return r;
  }
  auto pred = scores.argmax(1);
  const int k5 = std::min<int>(5, K);
  auto top = std::get<1>(scores.topk(k5, 1));
  r.top1 = pred.eq(labels).to(torch::kDouble).mean().item<double>();
  r.top5 = top.eq(labels.unsqueeze(1)).any(1).to(torch::kDouble).mean().item<double>();
  auto p = pred.accessor<std::int64_t, 1>();
  auto l = labels.accessor<std::int64_t, 1>();
  for (std::int64_t i = 0; i < N; ++i) r.confusion[l[i]][p[i]]++;
  for (int c = 0; c < K; ++c) {
    std::int64_t n = 0;
    for (auto v : r.confusion[c]) n += v;
    r.per_class.push_back(n ? static_cast<double>(r.confusion[c][c]) / n : 0.0);
  }
  return r;
}

EvalResult evaluate(Parallel& par, data::Loader& loader, const PredictFn& predict, int K, bool against_true) {
  // rows: K scores, the split position, the label evaluated against
  const auto rows = score_all(par, loader, [&](const data::Batch& b) {
    return torch::cat({predict(b).to(torch::kCPU).to(torch::kDouble), b.index.to(torch::kDouble).unsqueeze(1),
                       (against_true ? b.y_true : b.y).to(torch::kDouble).unsqueeze(1)}, 1);
  }, K + 2);
  NE_CHECK(rows.size(0) > 0, Error, "evaluation loader produced no batches");
  auto r = score_tensor_metrics(rows.narrow(1, 0, K).to(torch::kFloat).contiguous(),
                                rows.select(1, K + 1).to(torch::kLong).contiguous(), K);
  r.index = rows.select(1, K).to(torch::kLong).contiguous();
  return r;
}

void write_scores(const std::filesystem::path& path, const torch::Tensor& scores) {
  auto s = scores.to(torch::kCPU).to(torch::kFloat).contiguous();
  npy::save(path, {s.size(0), s.size(1)}, s.data_ptr<float>());
}

void write_confusion_csv(const std::filesystem::path& path, const EvalResult& r, const std::vector<std::string>& names) {
  const int K = static_cast<int>(r.confusion.size());
  std::string out = "true\\pred";
  for (int c = 0; c < K; ++c) out += "," + std::to_string(c);
  out += ",name\n";
  for (int c = 0; c < K; ++c) {
    out += std::to_string(c);
    for (int d = 0; d < K; ++d) out += "," + std::to_string(r.confusion[c][d]);
    std::string nm = c < static_cast<int>(names.size()) ? names[c] : "";
    for (auto& ch : nm)
      if (ch == ',') ch = ' ';
    out += "," + nm + "\n";
  }
  fs::write_text_atomic(path, out);
}

}  // namespace ne::train
