// The run config (pipeline_config.h): every shipped config parses, round-trips through its one
// declaration, and bad keys/values are errors naming the file, the section and the valid choices.
#include <catch2/catch.hpp>

#include <filesystem>

#include "common/config_extends.h"
#include "common/config_root.h"
#include "common/json_util.h"
#include "train/pipeline/pipeline_config.h"

using namespace ne;
using namespace ne::train;

namespace {
const std::filesystem::path kConfigs = std::filesystem::path(NE_TEST_DATA) / ".." / ".." / "configs";
// The ConfigError a run config "c.json" gets, or "no error".
std::string config_error(const nlohmann::json& j) {
  try {
    PipelineConfig::from_json(j, "c.json");
  } catch (const ConfigError& e) {
    return std::string(e.what());
  }
  return std::string("no error");
}
}  // namespace

TEST_CASE("every shipped run config parses and round-trips", "[unit][config]") {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(kConfigs)) {
    if (e.path().extension() != ".json") continue;
    auto j = read_config(e.path());  // as `run` reads it: its "extends" chain applied
    if (!j.contains("modalities") && !j.contains("coteach") && !j.contains("moe")) continue;  // a TrainConfig file
    INFO(e.path().string());
    // as `run` reads it: "root" taken out (the repository: paths written from it resolve there)
    CHECK(j.value("root", std::string()) == "..");
    const std::string written = j["dataset"].get<std::string>();
    const auto root = ConfigRoot::take(j, e.path());
    root.resolve_keys(j, run_config_path_keys());
    CHECK(std::filesystem::weakly_canonical(std::filesystem::absolute(j["dataset"].get<std::string>())) ==
          std::filesystem::weakly_canonical(kConfigs / ".." / written));
    auto pc = PipelineConfig::from_json(j, e.path().string());
    auto again = PipelineConfig::from_json(pc.to_json(), "round trip");
    CHECK(again.to_json() == pc.to_json());
    ++n;
  }
  CHECK(n >= 4);  // demo, demo-baselines, the NW-UCLA ones
}

TEST_CASE("run config sections are typed: values land in the structs, defaults stay", "[unit][config]") {
  const nlohmann::json j = {{"name", "x"},
                            {"noise", {{"type", "asymmetric"}, {"ratio", 0.4}}},
                            {"synth", {{"frames", 40}, {"classes", 4}}},
                            {"baselines", {{"methods", {"npc"}}, {"npc", {{"knn", 7}, {"batch_size", 8}}}}},
                            {"moe", {{"fuse", "probs"}, {"gate_base_channels", 16}, {"train", {{"epochs", 3}}}}},
                            {"ensemble", {{"choose", "val"}}}};
  auto pc = PipelineConfig::from_json(j, "c.json");
  REQUIRE(pc.noise);
  CHECK(pc.noise->type == noise::NoiseType::asymmetric);
  CHECK(pc.noise->ratio == 0.4);
  CHECK(pc.noise->seed == 1);  // default kept
  REQUIRE(pc.synth);
  CHECK(pc.synth->max_frames == 40);
  CHECK(pc.synth->max_length == 40);  // defaults to the stored length
  CHECK(pc.synth->classes == 4);
  REQUIRE(pc.baselines);
  CHECK((pc.baselines->methods == std::vector<BaselineKind>{BaselineKind::npc}));
  CHECK(pc.baselines->npc.npc.knn == 7);
  CHECK(pc.baselines->npc.npc.epochs == NpcConfig{}.epochs);
  CHECK(pc.baselines->npc.batch_size == 8);
  CHECK(pc.moe.options.fuse == models::MoeFuse::probs);
  CHECK(pc.moe.options.gate_base_channels == 16);
  CHECK(pc.moe.options.cache_experts == false);
  CHECK(pc.moe.train.at("epochs") == 3);
  CHECK(pc.ensemble.choose == EnsembleChoice::val);
  CHECK(pc.ensemble.weights == std::vector<double>{0.6, 0.6, 0.4});
  CHECK(pc.modalities.size() == 3);
  // absent optional sections stay absent
  auto bare = PipelineConfig::from_json({{"name", "y"}}, "c.json");
  CHECK(!bare.noise);
  CHECK(!bare.synth);
  CHECK(!bare.baselines);
}

TEST_CASE("run config errors name the file, the section, the key and the valid values", "[unit][config]") {
  const auto err = config_error;
  CHECK_THAT(err({{"moe", {{"gate_base_channel", 16}}}}),
             Catch::Contains("c.json: moe: unknown key 'gate_base_channel'") && Catch::Contains("did you mean 'gate_base_channels'?"));
  CHECK_THAT(err({{"moe", {{"fuse", "mean"}}}}), Catch::Contains("c.json: moe: key 'fuse'") && Catch::Contains("valid: logits, probs"));
  CHECK_THAT(err({{"ensemble", {{"choose", "best"}}}}), Catch::Contains("valid: fixed, val"));
  CHECK_THAT(err({{"baselines", {{"methods", {"sop", "mixup"}}}}}), Catch::Contains("valid: sop, npc"));
  CHECK_THAT(err({{"noise", {{"type", "pairflip"}}}}), Catch::Contains("c.json: noise: key 'type'"));
  CHECK_THAT(err({{"noise", {{"ratio", "half"}}}}), Catch::Contains("wrong type"));
  CHECK_THAT(err({{"synth", {{"frame", 40}}}}), Catch::Contains("did you mean 'frames'?"));
  CHECK(err({{"modalities", {"joint", "bone"}}}) == "no error");  // a subset: see the modalities test case
  CHECK_THAT(err({{"modalities", {"motion", "joint"}}}), Catch::Contains("c.json: modalities must list one or more of "
                                                                         "joint, bone, motion, each once and in that order"));
  CHECK_THAT(err({{"modalities", {"joint", "bone", "depth"}}}), Catch::Contains("unknown modality 'depth'"));
  CHECK_THAT(err({{"ensemble", {{"weights", {0.5, 0.5}}}}}), Catch::Contains("one weight per modality"));
  CHECK_THAT(err({{"nmae", "x"}}), Catch::Contains("did you mean 'name'?"));
  // ranges (issue 14): keep fraction in (0, 1], noise ratio in [0, 1), run methods by name
  CHECK_THAT(err({{"select", {{"keep", 0.0}}}}), Catch::Contains("c.json: select.keep must be in (0, 1]"));
  CHECK_THAT(err({{"select", {{"keep", 1.5}}}}), Catch::Contains("select.keep must be in (0, 1]"));
  CHECK(err({{"select", {{"keep", 1.0}}}}) == "no error");
  CHECK_THAT(err({{"noise", {{"type", "symmetric"}, {"ratio", 1.0}}}}), Catch::Contains("c.json: noise.ratio must be in [0, 1)"));
  CHECK_THAT(err({{"methods", {"ce", "mixup"}}}), Catch::Contains("unknown run method 'mixup'") &&
                                                      Catch::Contains("valid: ce, sop, npc, noiseerasar"));
  // the training sections are TrainConfig overrides: their enums are typed too
  TrainConfig c;
  CHECK_THROWS_WITH(c.merge_json({{"data", {{"feeder", "kinetics"}}}}, "c.json: train"),
                    Catch::Contains("c.json: train: data: key 'feeder'") && Catch::Contains("valid: ntu, ucla"));
  CHECK_THROWS_WITH(c.merge_json({{"model", {{"backbone", "resnet"}}}}, "c.json: train"),
                    Catch::Contains("valid: ctrgcn, stgcn, hdgcn"));
  c.merge_json({{"modality", "bone"}, {"data", {{"feeder", "ucla"}}}, {"model", {{"backbone", "hdgcn"}}}}, "t");
  CHECK(c.modality == data::Modality::bone);
  CHECK(c.data.feeder == data::Feeder::ucla);
  CHECK(c.model.backbone == models::Backbone::hdgcn);
  CHECK(c.to_json()["data"]["feeder"] == "ucla");
}

TEST_CASE("train config ranges: lr steps positive and increasing, gamma, warm-up", "[unit][config]") {
  TrainConfig c;
  c.dataset = "d";
  c.epochs = 30;
  c.schedule.steps = {23};
  CHECK_NOTHROW(c.validate());
  c.schedule.steps = {40};  // never fires: a warning, not an error (the official MoE recipe does it)
  CHECK_NOTHROW(c.validate());
  c.schedule.steps = {20, 10};
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("schedule.steps must be positive and increasing") && Catch::Contains("20, 10"));
  c.schedule.steps = {0};
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("schedule.steps must be positive"));
  c.schedule.steps = {23};
  c.schedule.gamma = 0;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("schedule.gamma must be in (0, 1]"));
  c.schedule.gamma = 0.1;
  c.schedule.warmup_epochs = -1;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("schedule.warmup_epochs must be >= 0"));
}

TEST_CASE("train config numbers out of an integer key's range are errors, not conversions", "[unit][config]") {
  // found by the train_config fuzz target (tests/fuzz/corpus/train_config/regress-int-out-of-range.json):
  // nlohmann's get<int> of 6.2e102 is undefined behaviour
  TrainConfig c;
  CHECK_THROWS_WITH(c.merge_json(nlohmann::json::parse(R"({"epochs": 6.2e102})"), "f.json"),
                    Catch::Contains("f.json") && Catch::Contains("'epochs'") && Catch::Contains("out of range"));
  CHECK_THROWS_WITH(c.merge_json(nlohmann::json::parse(R"({"schedule": {"steps": [10, 1e300]}})"), "f.json"),
                    Catch::Contains("'steps'") && Catch::Contains("out of range"));
  CHECK_THROWS_WITH(c.merge_json(nlohmann::json::parse(R"({"batch_size": 4294967296})"), "f.json"),
                    Catch::Contains("'batch_size'") && Catch::Contains("out of range"));
  CHECK_THROWS_WITH(c.merge_json(nlohmann::json::parse(R"({"epochs": 2.5})"), "f.json"), Catch::Contains("out of range"));
  c.merge_json(nlohmann::json::parse(R"({"epochs": 12.0, "schedule": {"steps": [4, 8]}})"), "f.json");  // integral: fine
  CHECK(c.epochs == 12);
  CHECK(c.schedule.steps == std::vector<int>{4, 8});
}

TEST_CASE("run config methods: the groups a run trains", "[unit][config]") {
  auto pc = PipelineConfig::from_json(nlohmann::json::object(), "c.json");
  CHECK(pc.runs(RunMethod::ce));
  CHECK(pc.runs(RunMethod::noiseerasar));
  CHECK_FALSE(pc.runs(RunMethod::sop));  // no baselines section
  pc = PipelineConfig::from_json({{"baselines", {{"methods", {"sop"}}}}}, "c.json");
  CHECK(pc.runs(RunMethod::sop));
  CHECK_FALSE(pc.runs(RunMethod::npc));
  pc = PipelineConfig::from_json({{"methods", {"npc"}}}, "c.json");
  CHECK(pc.runs(RunMethod::npc));
  CHECK(pc.runs(RunMethod::ce));  // NPC calibrates the ce classifier, so ce trains too
  CHECK_FALSE(pc.runs(RunMethod::noiseerasar));
  CHECK((pc.baseline_methods() == std::vector<BaselineKind>{BaselineKind::npc}));
  pc = PipelineConfig::from_json({{"methods", {"noiseerasar"}}, {"baselines", {{"methods", {"sop", "npc"}}}}}, "c.json");
  CHECK_FALSE(pc.runs(RunMethod::ce));
  CHECK(pc.baseline_methods().empty());  // an explicit list wins over baselines.methods
}

TEST_CASE("run config modalities: one or more of joint, bone, motion in that order, with their ensemble weights",
          "[unit][config]") {
  using data::Modality;
  auto pc = PipelineConfig::from_json({{"modalities", {"joint", "motion"}}}, "c.json");
  CHECK((pc.modalities == std::vector<Modality>{Modality::joint, Modality::motion}));
  CHECK(pc.ensemble.weights == std::vector<double>{0.6, 0.4});  // the reference's weights of those streams
  CHECK((PipelineConfig::from_json({{"modalities", {"b"}}}, "c.json").modalities == std::vector<Modality>{Modality::bone}));
  CHECK(PipelineConfig::from_json(pc.to_json(), "again").to_json() == pc.to_json());
  CHECK(PipelineConfig::from_json({{"name", "x"}}, "c.json").ensemble.weights == std::vector<double>{0.6, 0.6, 0.4});
  auto given = PipelineConfig::from_json({{"modalities", {"bone", "motion"}}, {"ensemble", {{"weights", {1.0, 2.0}}}}}, "c.json");
  CHECK(given.ensemble.weights == std::vector<double>{1.0, 2.0});
  const auto err = config_error;
  const std::string rule = "c.json: modalities must list one or more of joint, bone, motion, each once and in that order "
                           "(one co-taught expert each, fused by the CM-MoE gate in that order); got ";
  CHECK(err({{"modalities", nlohmann::json::array()}}) == rule + "[]");
  CHECK(err({{"modalities", {"bone", "joint"}}}) == rule + "[bone, joint]");
  CHECK(err({{"modalities", {"joint", "joint"}}}) == rule + "[joint, joint]");
  CHECK(err({{"modalities", {"joint", "bone_motion"}}}) == rule + "[joint, bone_motion]");
  CHECK_THAT(err({{"modalities", {"joint", "depth"}}}), Catch::Contains("unknown modality 'depth'"));
  CHECK_THAT(err({{"modalities", {"joint", "bone"}}, {"ensemble", {{"weights", {0.6, 0.6, 0.4}}}}}),
             Catch::Contains("ensemble.weights needs one weight per modality (2), got 3"));
  CHECK_THAT(err({{"modalities", {"bone"}}, {"pretrain", {{"baselines", true}}}}),
             Catch::Contains("c.json: pretrain.baselines warm-starts ce-joint and sop-joint from pretrain-joint"));
  CHECK(err({{"modalities", {"bone"}}, {"pretrain", {{"baselines", false}}}}) == "no error");
}
