#include "data/kinds.h"

#include <nlohmann/json.hpp>

#include "common/config_fields.h"
#include "common/error.h"

namespace ne::config {
template <>
struct EnumNames<data::Feeder> {
  static constexpr const char* what = "feeder";
  static constexpr std::pair<data::Feeder, const char*> all[] = {{data::Feeder::ntu, "ntu"}, {data::Feeder::ucla, "ucla"}};
};
}  // namespace ne::config

namespace ne::data {

Modality parse_modality(const std::string& s) {
  if (s == "joint" || s == "j") return Modality::joint;
  if (s == "bone" || s == "b") return Modality::bone;
  if (s == "motion" || s == "m" || s == "vel") return Modality::motion;
  if (s == "bone_motion" || s == "bm" || s == "bone-motion") return Modality::bone_motion;
  throw ConfigError(fmt::format("unknown modality '{}' (valid: joint, bone, motion, bone_motion)", s));
}

const char* modality_name(Modality m) {
  switch (m) {
    case Modality::joint: return "joint";
    case Modality::bone: return "bone";
    case Modality::motion: return "motion";
    case Modality::bone_motion: return "bone_motion";
  }
  return "?";
}

void to_json(nlohmann::json& j, Modality m) { j = modality_name(m); }
void from_json(const nlohmann::json& j, Modality& m) { m = parse_modality(j.get<std::string>()); }

Feeder parse_feeder(const std::string& s) { return config::enum_parse<Feeder>(s); }
std::string feeder_name(Feeder f) { return config::enum_name(f); }
void to_json(nlohmann::json& j, Feeder f) { j = feeder_name(f); }
void from_json(const nlohmann::json& j, Feeder& f) { f = parse_feeder(j.get<std::string>()); }

}  // namespace ne::data
