#include <torch/torch.h>

#include "train/engine/evaluator.h"

#include "common/error.h"
#include "common/fs.h"
#include "common/npy.h"
#include "dist/world.h"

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

namespace {

// A multi-process job scores disjoint batches on each process; every process then holds every
// row, in the loader's order (each batch lies wholly in one process; rows keep their order).
void gather_rows(torch::Tensor& scores, torch::Tensor& index, torch::Tensor& labels, torch::Tensor& batch) {
  const auto K = scores.size(1);
  auto packed = torch::cat({scores.to(torch::kDouble), index.to(torch::kDouble).unsqueeze(1),
                            labels.to(torch::kDouble).unsqueeze(1), batch.to(torch::kDouble).unsqueeze(1)}, 1);
  auto all = torch::cat(dist::all_gather_rows(packed));
  auto order = std::get<1>(all.select(1, K + 2).sort(/*stable=*/true, 0, false));
  all = all.index_select(0, order);
  scores = all.narrow(1, 0, K).to(torch::kFloat).contiguous();
  index = all.select(1, K).to(torch::kLong).contiguous();
  labels = all.select(1, K + 1).to(torch::kLong).contiguous();
  batch = all.select(1, K + 2).to(torch::kLong).contiguous();
}

}  // namespace

EvalResult evaluate(data::Loader& loader, const PredictFn& predict, int K, bool against_true) {
  std::vector<torch::Tensor> scores, index, labels, batch;
  if (dist::active()) loader.set_batch_shard(dist::rank(), dist::world_size());
  {
    torch::NoGradGuard ng;
    loader.start_epoch(0);
    while (auto b = loader.next()) {
      scores.push_back(predict(*b).to(torch::kCPU).to(torch::kFloat));
      index.push_back(b->index);
      labels.push_back(against_true ? b->y_true : b->y);
      batch.push_back(torch::full({b->index.size(0)}, b->batch_index, torch::kLong));
    }
  }
  torch::Tensor s, i, l, bi;
  if (scores.empty()) {  // a process with no batch (fewer batches than processes)
    s = torch::empty({0, K}, torch::kFloat);
    i = l = bi = torch::empty({0}, torch::kLong);
  } else {
    s = torch::cat(scores), i = torch::cat(index), l = torch::cat(labels), bi = torch::cat(batch);
  }
  if (dist::active()) {
    loader.set_batch_shard(0, 1);
    gather_rows(s, i, l, bi);
  }
  NE_CHECK(s.size(0) > 0, Error, "evaluation loader produced no batches");
  auto r = score_tensor_metrics(s, l, K);
  r.index = i;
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
