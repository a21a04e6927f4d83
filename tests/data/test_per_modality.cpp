// data::PerModality (the per-modality values of a run: experts, scores, gate weights, flags) and
// the check of a run's stream list.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

#include "common/error.h"
#include "common/vocabulary.h"
#include "data/per_modality.h"

using namespace ne;
using data::Modality;

TEST_CASE("PerModality: modality order whatever the order set, names, lookups, JSON", "[unit][modality]") {
  data::PerModality<std::string> p;
  CHECK(p.empty());
  p.set(Modality::motion, "m.pt");
  p.set(Modality::joint, "j.pt");
  p.set(Modality::bone, "b.pt");
  REQUIRE(p.size() == 3);
  std::vector<Modality> seen;
  std::vector<std::string> values;
  for (const auto& [m, v] : p) seen.push_back(m), values.push_back(v);
  CHECK((seen == std::vector<Modality>{Modality::joint, Modality::bone, Modality::motion}));
  CHECK(values == std::vector<std::string>{"j.pt", "b.pt", "m.pt"});
  CHECK((p.modalities() == seen));
  CHECK(p.values() == values);
  CHECK(p.names() == "joint+bone+motion");
  CHECK(p.names(", ") == "joint, bone, motion");
  CHECK((std::vector<Modality>(data::kStreams.begin(), data::kStreams.end()) == seen));
  // set replaces; at / has
  p.set(Modality::bone, "b2.pt");
  CHECK(p.size() == 3);
  CHECK(p.at(Modality::bone) == "b2.pt");
  CHECK(p.has(Modality::motion));
  CHECK_FALSE(p.has(Modality::bone_motion));
  p.at(Modality::joint) = "j2.pt";
  CHECK(p.values().front() == "j2.pt");
  // a subset
  data::PerModality<double> w = {{Modality::motion, 0.25}, {Modality::joint, 0.75}};
  CHECK(w.names() == "joint+motion");
  CHECK_THROWS_WITH(w.at(Modality::bone), "no bone value (modalities here: joint, motion)");
  const nlohmann::json j = w;
  CHECK(j == nlohmann::json{{"joint", 0.75}, {"motion", 0.25}});
  CHECK((w == data::PerModality<double>{{Modality::joint, 0.75}, {Modality::motion, 0.25}}));
  CHECK(data::modality_names({Modality::bone, Modality::motion}) == "bone+motion");
}

TEST_CASE("a run's streams: one or more of joint, bone, motion, each once, in that order", "[unit][modality]") {
  auto check = [](std::vector<Modality> ms) {
    try {
      data::check_streams(ms, "run.json");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("ok");
  };
  CHECK(check({Modality::joint, Modality::bone, Modality::motion}) == "ok");
  CHECK(check({Modality::joint}) == "ok");
  CHECK(check({Modality::bone, Modality::motion}) == "ok");
  CHECK(check({Modality::joint, Modality::motion}) == "ok");
  const std::string rule = "run.json: modalities must list one or more of joint, bone, motion, each once and in that "
                           "order (one co-taught expert each, fused by the CM-MoE gate in that order); got ";
  CHECK(check({}) == rule + "[]");
  CHECK(check({Modality::motion, Modality::joint}) == rule + "[motion, joint]");
  CHECK(check({Modality::bone, Modality::bone}) == rule + "[bone, bone]");
  CHECK(check({Modality::bone_motion}) == rule + "[bone_motion]");
}

TEST_CASE("the torch-free stream names (common/vocabulary.h) are data::kStreams' names, in order", "[unit][modality]") {
  std::vector<std::string> names;
  for (const auto m : data::kStreams) names.emplace_back(data::modality_name(m));
  CHECK(names == vocab::stream_names());
}
