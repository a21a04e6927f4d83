#pragma once
// The data layer's enumerations, named in configs: the input modality and the feeder. Parsed
// from their names once, at the config boundary (also from JSON: to_json / from_json).
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace ne::data {

//   joint       the coordinates as stored
//   bone        bone[v1] = joint[v1] - joint[v2] for the dataset's bone pairs (others zero)
//   motion      m[:, :, t] = x[:, :, t+1] - x[:, :, t], last frame zero (joint motion)
//   bone_motion the motion of the bone stream
enum class Modality { joint, bone, motion, bone_motion };
Modality parse_modality(const std::string& s);  // joint|bone|motion|bone_motion (also j, b, m, bm)
const char* modality_name(Modality m);
void to_json(nlohmann::json& j, Modality m);
void from_json(const nlohmann::json& j, Modality& m);

// ntu: the CTR-GCN NTU feeder (valid-frame crop + resize, random rotation);
// ucla: the CTR-GCN NW-UCLA feeder (random window, +-60 degree rotation, 0.5-1.5 scale)
enum class Feeder { ntu, ucla };
Feeder parse_feeder(const std::string& s);  // ConfigError listing the valid names
std::string feeder_name(Feeder f);
void to_json(nlohmann::json& j, Feeder f);
void from_json(const nlohmann::json& j, Feeder& f);

}  // namespace ne::data
