#include "models/grad_error.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <sstream>

#include "common/error.h"
#include "models/autocast.h"

namespace ne::models {

namespace {

bool is_number(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

struct Pass {
  torch::Tensor logits;
  double loss = 0;
  std::map<std::string, torch::Tensor> grads;
};

Pass one_pass(Classifier& net, const torch::Tensor& x, const torch::Tensor& y, Precision p) {
  for (auto& q : net->parameters())
    if (q.grad().defined()) q.grad().zero_();
  set_forward_precision(p);
  torch::Tensor out;
  {
    AutocastScope scope(p, x.device().type());
    out = net->forward(x);
  }
  auto loss = torch::nn::functional::cross_entropy(out.to(torch::kFloat32), y);
  loss.backward();
  Pass r;
  r.logits = out.detach().to(torch::kFloat32);
  r.loss = loss.item<double>();
  for (const auto& kv : net->named_parameters())
    if (kv.value().grad().defined()) r.grads[kv.key()] = kv.value().grad().detach().clone();
  return r;
}

double rel(const torch::Tensor& a, const torch::Tensor& b) {
  const double d = b.norm().item<double>();
  return d > 0 ? (a - b).norm().item<double>() / d : 0.0;
}

}  // namespace

std::string grad_group(const std::string& key) {
  std::stringstream in(key);
  std::string part, out;
  bool first = true;
  while (std::getline(in, part, '.')) {
    const bool layer = first && part.size() > 1 && part[0] == 'l' && is_number(part.substr(1));
    first = false;
    if (layer || is_number(part)) continue;
    out += (out.empty() ? "" : ".") + part;
  }
  return out;
}

GradErrorReport grad_error(Classifier& net, const torch::Tensor& x, const torch::Tensor& y, Precision p) {
  NE_CHECK(x.size(0) == y.size(0), ConfigError, "grad error: {} inputs for {} labels", x.size(0), y.size(0));
  net->train(true);
  struct Restore {  // the process's forward precision as it was, also when a pass throws
    Precision before = forward_precision();
    ~Restore() { set_forward_precision(before); }
  } restore;
  GradErrorReport rep;
  rep.precision = resolve_precision(p, x.device());
  const auto ref = one_pass(net, x, y, Precision::fp32);
  const auto low = one_pass(net, x, y, rep.precision);
  rep.logits_rel_error = rel(low.logits, ref.logits);
  rep.loss_fp32 = ref.loss;
  rep.loss_p = low.loss;
  double all_norm = 0;
  for (const auto& [k, g] : ref.grads) all_norm += g.norm().pow(2).item<double>();
  std::map<std::string, std::pair<std::vector<torch::Tensor>, std::vector<torch::Tensor>>> groups;
  std::vector<torch::Tensor> all_low, all_ref;
  for (const auto& [k, g] : ref.grads) {
    // a conv bias feeding a BatchNorm has a zero gradient in exact arithmetic: its rounding
    // residue is no error of the precision's, so it is left out of the total (and counted)
    auto& grp = groups[grad_group(k)];
    grp.first.push_back(low.grads.at(k).flatten());
    grp.second.push_back(g.flatten());
    if (g.norm().item<double>() < 1e-6 * std::sqrt(all_norm)) {
      ++rep.excluded;
      continue;
    }
    all_low.push_back(low.grads.at(k).flatten());
    all_ref.push_back(g.flatten());
  }
  if (!all_ref.empty()) rep.all_rel_error = rel(torch::cat(all_low), torch::cat(all_ref));
  for (const auto& [name, ab] : groups) {
    const auto a = torch::cat(ab.first), b = torch::cat(ab.second);
    const double norm = b.norm().item<double>();
    rep.groups.push_back({name, static_cast<int>(ab.first.size()), norm, rel(a, b), norm < 1e-6 * std::sqrt(all_norm)});
  }
  return rep;
}

}  // namespace ne::models
