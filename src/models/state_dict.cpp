#include "models/state_dict.h"

#include <torch/torch.h>

#include <map>
#include <set>
#include <sstream>

#include "common/error.h"

namespace ne::models {
namespace {
std::string shape_str(c10::IntArrayRef s) {
  std::string r = "[";
  for (size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + "]";
}
bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }
}  // namespace

StateDict module_state_dict(const torch::nn::Module& m, const std::string& prefix) {
  StateDict sd;
  for (const auto& p : m.named_parameters(false)) sd.emplace_back(prefix + p.key(), p.value());
  for (const auto& b : m.named_buffers(false)) sd.emplace_back(prefix + b.key(), b.value());
  for (const auto& c : m.named_children()) {
    auto sub = module_state_dict(*c.value(), prefix + c.key() + ".");
    sd.insert(sd.end(), sub.begin(), sub.end());
  }
  return sd;
}

StateDict classifier_state_dict(const ClassifierImpl& m) {
  auto sd = module_state_dict(m);
  for (const auto& [alias, canon] : m.state_dict_aliases()) {
    StateDict extra;
    size_t last = sd.size();
    for (size_t i = 0; i < sd.size(); ++i)
      if (starts_with(sd[i].first, canon)) {
        extra.emplace_back(alias + sd[i].first.substr(canon.size()), sd[i].second);
        last = i;
      }
    if (!extra.empty()) sd.insert(sd.begin() + static_cast<std::ptrdiff_t>(last + 1), extra.begin(), extra.end());
  }
  return sd;
}

std::string describe(const StateDict& sd) {
  std::string out;
  for (const auto& [k, v] : sd) out += k + " " + shape_str(v.sizes()) + "\n";
  return out;
}

void load_classifier_state(ClassifierImpl& m, StateDict entries, const std::string& what) {
  std::map<std::string, torch::Tensor> in;
  for (auto& [k, v] : entries) in[starts_with(k, "module.") ? k.substr(7) : k] = v;
  auto own = classifier_state_dict(m);
  std::set<std::string> aliases_of;
  std::vector<std::string> missing, unexpected, bad_shape;
  std::set<std::string> own_names;
  for (auto& [k, v] : own) {
    own_names.insert(k);
    auto it = in.find(k);
    if (it == in.end()) {
      missing.push_back(k);
    } else if (it->second.sizes() != v.sizes()) {
      bad_shape.push_back(fmt::format("{}: file {} vs model {}", k, shape_str(it->second.sizes()), shape_str(v.sizes())));
    }
  }
  for (auto& [k, v] : in)
    if (!own_names.count(k)) unexpected.push_back(k);
  // Alias entries (e.g. HD-GCN conv_d) are optional in the file: a file written by a module without the
  // duplicate registration is accepted.
  std::map<std::string, std::string> alias_to_canon;
  for (const auto& [alias, canon] : m.state_dict_aliases())
    for (auto& [k, v] : own)
      if (starts_with(k, alias)) alias_to_canon[k] = canon + k.substr(alias.size());
  missing.erase(std::remove_if(missing.begin(), missing.end(), [&](const std::string& k) { return alias_to_canon.count(k) > 0; }),
                missing.end());
  if (!missing.empty() || !unexpected.empty() || !bad_shape.empty()) {
    auto list = [](const std::vector<std::string>& v) {
      std::string s;
      for (size_t i = 0; i < v.size() && i < 40; ++i) s += (i ? ", " : "") + v[i];
      if (v.size() > 40) s += fmt::format(", ... ({} in all)", v.size());
      return s;
    };
    std::string msg = what + ": state dict does not match the model";
    if (!missing.empty()) msg += "; missing keys: " + list(missing);
    if (!unexpected.empty()) msg += "; unexpected keys: " + list(unexpected);
    if (!bad_shape.empty()) msg += "; shape mismatches: " + list(bad_shape);
    throw CheckpointError(msg);
  }
  torch::NoGradGuard ng;
  for (auto& [k, v] : own) {
    auto it = in.find(k);
    if (alias_to_canon.count(k)) {
      if (it != in.end()) {
        auto canon = in.at(alias_to_canon[k]);
        NE_CHECK(torch::equal(canon.to(torch::kCPU).to(torch::kFloat64), it->second.to(torch::kCPU).to(torch::kFloat64)),
                 CheckpointError, "{}: alias '{}' differs from '{}'", what, k, alias_to_canon[k]);
      }
      continue;
    }
    v.copy_(it->second.to(v.device()).to(v.scalar_type()));
  }
}

}  // namespace ne::models
