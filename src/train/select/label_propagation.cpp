#include <torch/torch.h>

#include "train/select/label_propagation.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>

#include "common/error.h"
#include "train/select/knn.h"

namespace ne::train {

namespace {

// The symmetrically normalised kNN graph as an edge list (each kNN pair once; W = A + A^T).
struct Graph {
  torch::Tensor from, to;  // (E,) long
  torch::Tensor value;     // (E,) double: S's entry for both (from, to) and (to, from)
  std::int64_t n = 0;
  // S x (x: (N, C))
  torch::Tensor apply(const torch::Tensor& x) const {
    auto out = torch::zeros_like(x);
    out.index_add_(0, from, value.unsqueeze(1) * x.index_select(0, to));
    out.index_add_(0, to, value.unsqueeze(1) * x.index_select(0, from));
    return out;
  }
  torch::Tensor dense() const {
    auto s = torch::zeros({n, n}, torch::kDouble);
    s.index_put_({from, to}, value, /*accumulate=*/true);
    s.index_put_({to, from}, value, /*accumulate=*/true);
    return s;
  }
};

// nn: every sample's neighbours, most similar first (at least k of them)
Graph knn_graph(const Neighbours& nn, int k, double gamma) {
  Graph g;
  g.n = nn.index.size(0);
  g.from = torch::arange(g.n, torch::kLong).unsqueeze(1).expand({g.n, k}).reshape({-1});
  g.to = nn.index.narrow(1, 0, k).reshape({-1});
  auto w = nn.similarity.narrow(1, 0, k).to(torch::kDouble).clamp_min(0).pow(gamma).reshape({-1});
  auto degree = torch::zeros({g.n}, torch::kDouble);
  degree.index_add_(0, g.from, w);
  degree.index_add_(0, g.to, w);
  auto inv_sqrt = torch::where(degree > 0, degree.rsqrt(), torch::zeros_like(degree));
  g.value = w * inv_sqrt.index_select(0, g.from) * inv_sqrt.index_select(0, g.to);
  return g;
}

// Solves (I - alpha S) X = B column by column (all columns at once): conjugate gradients, the
// matrix being symmetric positive definite (S's eigenvalues lie in [-1, 1], alpha < 1).
torch::Tensor solve(const Graph& g, const torch::Tensor& b, const PropagationOptions& o) {
  auto A = [&](const torch::Tensor& x) { return x - o.alpha * g.apply(x); };
  auto x = b.clone();
  auto r = b - A(x);
  auto p = r.clone();
  auto rr = (r * r).sum(0);
  const auto stop = (b * b).sum(0) * (o.tol * o.tol);
  for (int it = 0; it < o.max_iter && (rr > stop).any().item<bool>(); ++it) {
    auto Ap = A(p);
    auto step = rr / (p * Ap).sum(0).clamp_min(1e-300);
    x += step * p;
    r -= step * Ap;
    auto rr_next = (r * r).sum(0);
    p = r + (rr_next / rr.clamp_min(1e-300)) * p;
    rr = rr_next;
  }
  return x;
}

// (N, C): the leave-one-out shares (R Y - diag(R) Y, rows normalised), R = (I - alpha S)^-1
// (the (1 - alpha) factor cancels in the normalisation).
torch::Tensor loo_shares(const Graph& g, const torch::Tensor& y, const PropagationOptions& o) {
  torch::Tensor f, diag;
  if (g.n <= o.dense_limit) {
    auto r = torch::inverse(torch::eye(g.n, torch::kDouble) - o.alpha * g.dense());
    diag = r.diagonal().clone();
    f = r.matmul(y);
  } else {  // Hutchinson: E[z * (R z)] = diag(R) for Rademacher z
    auto gen = at::make_generator<at::CPUGeneratorImpl>(o.seed);
    auto z = torch::bernoulli(torch::full({g.n, o.probes}, 0.5, torch::kDouble), gen) * 2 - 1;
    diag = (z * solve(g, z, o)).mean(1);
    f = solve(g, y, o);
  }
  f = (f - diag.unsqueeze(1) * y).clamp_min(0);  // R has no negative entry; only rounding gives one
  auto sum = f.sum(1, true);
  return torch::where(sum > 0, f / sum.clamp_min(1e-300), y);
}

void check_input(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int num_classes,
                 const PropagationOptions& o) {
  NE_CHECK(emb.dim() == 2 && emb.size(0) == static_cast<std::int64_t>(labels.size()), Error,
           "label propagation: an (N, D) embedding for N = {} labels, got {}", labels.size(), c10::str(emb.sizes()));
  NE_CHECK(num_classes >= 2, ConfigError, "label propagation: {} classes, need at least 2", num_classes);
  NE_CHECK(o.alpha > 0 && o.alpha < 1, ConfigError, "label propagation: alpha {} must be in (0, 1)", o.alpha);
  NE_CHECK(o.gamma > 0, ConfigError, "label propagation: gamma {} must be > 0", o.gamma);
  NE_CHECK(o.max_iter >= 1 && o.tol > 0 && o.probes >= 1, ConfigError,
           "label propagation: max_iter {}, tol {} and probes {} must be positive", o.max_iter, o.tol, o.probes);
  for (auto y : labels)
    NE_CHECK(y >= 0 && y < num_classes, DataError, "label propagation: label {} outside 0..{}", y, num_classes - 1);
  NE_CHECK(torch::isfinite(emb).all().item<bool>(), DataError, "label propagation: the embedding holds NaN or Inf");
}

torch::Tensor one_hot(const std::vector<std::int64_t>& labels, int num_classes) {
  return torch::one_hot(torch::tensor(labels, torch::kLong), num_classes).to(torch::kDouble);
}

}  // namespace

torch::Tensor propagate_labels(const torch::Tensor& emb, const std::vector<std::int64_t>& labels, int num_classes,
                               const PropagationOptions& o) {
  check_input(emb, labels, num_classes, o);
  torch::NoGradGuard ng;
  return loo_shares(knn_graph(cosine_knn(emb, emb, o.k, true), o.k, o.gamma), one_hot(labels, num_classes), o);
}

std::vector<std::int64_t> propagated_labels(const torch::Tensor& shares) {
  NE_CHECK(shares.dim() == 2, Error, "propagated_labels: (N, C) shares, got {}", c10::str(shares.sizes()));
  auto a = shares.argmax(1).to(torch::kLong).contiguous();
  return {a.data_ptr<std::int64_t>(), a.data_ptr<std::int64_t>() + a.numel()};
}

PropagationChoice choose_propagation(const std::vector<torch::Tensor>& embs, const std::vector<std::int64_t>& labels,
                                     int num_classes, const std::vector<int>& ks, const std::vector<double>& alphas,
                                     PropagationOptions base) {
  NE_CHECK(!embs.empty() && !ks.empty() && !alphas.empty(), ConfigError,
           "label propagation: needs an embedding, a k and an alpha to try");
  const int kmax = *std::max_element(ks.begin(), ks.end());
  std::vector<Neighbours> nns;
  for (double a : alphas)
    NE_CHECK(a > 0 && a < 1, ConfigError, "label propagation: alpha {} must be in (0, 1)", a);
  base.k = kmax;
  base.alpha = alphas.front();
  for (const auto& e : embs) {
    check_input(e, labels, num_classes, base);  // once per embedding; every alpha checked above
    torch::NoGradGuard ng;
    nns.push_back(cosine_knn(e, e, kmax, true));
  }
  torch::NoGradGuard ng;
  const auto y = one_hot(labels, num_classes);
  const auto given = torch::tensor(labels, torch::kLong);
  PropagationChoice best;
  double best_agree = -1;
  for (int k : ks)
    for (double a : alphas) {
      PropagationOptions o = base;
      o.k = k, o.alpha = a;
      auto shares = torch::zeros_like(y);
      for (const auto& nn : nns) shares += loo_shares(knn_graph(nn, k, o.gamma), y, o) / double(nns.size());
      const double agree = shares.argmax(1).eq(given).to(torch::kDouble).mean().item<double>();
      best.tried.push_back({{"k", k}, {"alpha", a}, {"agreement", agree}});
      if (agree > best_agree) best_agree = agree, best.options = o, best.shares = shares;
    }
  return best;
}

}  // namespace ne::train
