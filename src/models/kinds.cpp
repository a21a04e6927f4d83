#include "models/kinds.h"

#include <nlohmann/json.hpp>

#include "common/config_fields.h"

namespace ne::config {
template <>
struct EnumNames<models::Backbone> {
  static constexpr const char* what = "backbone";
  static constexpr std::pair<models::Backbone, const char*> all[] = {
      {models::Backbone::ctrgcn, "ctrgcn"}, {models::Backbone::stgcn, "stgcn"}, {models::Backbone::hdgcn, "hdgcn"}};
};
template <>
struct EnumNames<models::MoeFuse> {
  static constexpr const char* what = "MoE fuse mode";
  static constexpr std::pair<models::MoeFuse, const char*> all[] = {{models::MoeFuse::logits, "logits"},
                                                                   {models::MoeFuse::probs, "probs"}};
};
}  // namespace ne::config

namespace ne::models {

Backbone parse_backbone(const std::string& s) { return config::enum_parse<Backbone>(s); }
std::string backbone_name(Backbone b) { return config::enum_name(b); }
const std::vector<std::string>& backbone_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (auto& [v, name] : config::EnumNames<Backbone>::all) n.emplace_back(name);
    return n;
  }();
  return names;
}
void to_json(nlohmann::json& j, Backbone b) { j = backbone_name(b); }
void from_json(const nlohmann::json& j, Backbone& b) { b = parse_backbone(j.get<std::string>()); }

MoeFuse parse_moe_fuse(const std::string& s) { return config::enum_parse<MoeFuse>(s); }
std::string moe_fuse_name(MoeFuse f) { return config::enum_name(f); }
void to_json(nlohmann::json& j, MoeFuse f) { j = moe_fuse_name(f); }
void from_json(const nlohmann::json& j, MoeFuse& f) { f = parse_moe_fuse(j.get<std::string>()); }

}  // namespace ne::models
