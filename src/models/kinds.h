#pragma once
// The model layer's enumerations, named in configs and model specs: the backbone and the CM-MoE
// fusion. Parsed from their names once, at the config boundary (also from JSON).
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace ne::models {

enum class Backbone { ctrgcn, stgcn, hdgcn };
Backbone parse_backbone(const std::string& s);  // ConfigError listing the valid names
std::string backbone_name(Backbone b);
const std::vector<std::string>& backbone_names();  // every valid name, in enum order
void to_json(nlohmann::json& j, Backbone b);
void from_json(const nlohmann::json& j, Backbone& b);

// logits: gate-weighted sum of the experts' logits (reference code); probs: of their softmax (paper Eq. 2)
enum class MoeFuse { logits, probs };
MoeFuse parse_moe_fuse(const std::string& s);  // "logits" | "probs", ConfigError otherwise
std::string moe_fuse_name(MoeFuse f);
void to_json(nlohmann::json& j, MoeFuse f);
void from_json(const nlohmann::json& j, MoeFuse& f);

}  // namespace ne::models
