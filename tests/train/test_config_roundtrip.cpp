// Audit tests (issue 28): a TrainConfig round trip keeps every field's value (every leaf changed
// from its default, then parse -> to_json -> parse), and the score ensemble's weights against a
// hand-computed fusion.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>

#include "train/config.h"
#include "train/pipeline/ensemble.h"

using namespace ne::train;

namespace {
// Every number and bool of j changed (ints + 1, doubles * 0.5 + 0.25, bools flipped), recursively;
// strings (enums, paths) and arrays are left as they are.
nlohmann::json perturbed(const nlohmann::json& j) {
  if (j.is_object()) {
    nlohmann::json o = nlohmann::json::object();
    for (auto it = j.begin(); it != j.end(); ++it) o[it.key()] = perturbed(it.value());
    return o;
  }
  if (j.is_boolean()) return !j.get<bool>();
  if (j.is_number_unsigned()) return j.get<std::uint64_t>() + 1;
  if (j.is_number_integer()) return j.get<std::int64_t>() + 1;
  if (j.is_number_float()) return j.get<double>() * 0.5 + 0.25;
  return j;
}
std::size_t leaves(const nlohmann::json& j) {
  if (!j.is_object()) return 1;
  std::size_t n = 0;
  for (const auto& v : j) n += leaves(v);
  return n;
}
}  // namespace

TEST_CASE("train config: parse -> to_json -> parse keeps every field's changed value", "[unit][config]") {
  TrainConfig c;
  auto j = c.to_json();
  // the enums and strings set to non-defaults by name
  j["method"]["name"] = "sop";
  j["optim"]["name"] = "adam";
  j["schedule"]["kind"] = "cosine";
  j["model"]["backbone"] = "hdgcn";
  j["modality"] = "bone";
  j["expert_checkpoint"] = "last";
  j["labels"] = "sym50";
  j["init_from"] = "enc.pt";
  j["method"]["small_loss_knn"] = "agreement.npy";
  j["method"]["forget_rate"] = 0.3;  // a given rate (the default, the true ratio, is written as -1)
  j["pretrain"] = nlohmann::json::object();  // the optional section present
  j["precision"] = "bf16";  // absent by default (fp32 is stored as absent)
  TrainConfig with_section;
  with_section.merge_json(j, "defaults of the optional sections");
  auto want = perturbed(with_section.to_json());
  REQUIRE(leaves(want) > 60);
  TrainConfig a;
  a.merge_json(want, "perturbed.json");
  const auto once = a.to_json();
  TrainConfig b;
  b.merge_json(once, "round trip");
  // every leaf: the value it was given, after one and after two trips
  std::function<void(const nlohmann::json&, const nlohmann::json&, const nlohmann::json&, const std::string&)> same;
  same = [&](const nlohmann::json& w, const nlohmann::json& x, const nlohmann::json& y, const std::string& path) {
    if (w.is_object()) {
      for (auto it = w.begin(); it != w.end(); ++it) {
        INFO(path + "." + it.key());
        REQUIRE(x.contains(it.key()));
        REQUIRE(y.contains(it.key()));
        same(it.value(), x.at(it.key()), y.at(it.key()), path + "." + it.key());
      }
      return;
    }
    INFO(path << ": wanted " << w.dump() << ", got " << x.dump() << " then " << y.dump());
    if (w.is_number_float())
      CHECK((x.get<double>() == w.get<double>() && y.get<double>() == w.get<double>()));
    else
      CHECK((x == w && y == w));
  };
  same(want, once, b.to_json(), "config");
}

TEST_CASE("ensemble: the weighted sum of the streams' softmax, against hand-computed values", "[unit][ensemble]") {
  // two streams, one sample, two classes: softmax([0, ln 3]) = [0.25, 0.75], softmax([ln 4, 0]) = [0.8, 0.2]
  auto s0 = torch::tensor({{0.f, std::log(3.f)}});
  auto s1 = torch::tensor({{std::log(4.f), 0.f}});
  auto e = ensemble_scores({s0, s1}, {0.6, 0.4});
  // 0.6 * 0.25 + 0.4 * 0.8 = 0.47 ; 0.6 * 0.75 + 0.4 * 0.2 = 0.53
  CHECK(e[0][0].item<float>() == Approx(0.47f).margin(1e-6));
  CHECK(e[0][1].item<float>() == Approx(0.53f).margin(1e-6));
  // the weights need not sum to 1: the sum scales (0.6/0.6/0.4 is the reference's default)
  auto f = ensemble_scores({s0, s1}, {1.2, 0.8});
  CHECK(f[0][0].item<float>() == Approx(0.94f).margin(1e-6));
  // a zero weight drops a stream
  auto g = ensemble_scores({s0, s1}, {0.0, 1.0});
  CHECK(g[0][1].item<float>() == Approx(0.2f).margin(1e-6));
}

TEST_CASE("train config: precision fp32 is stored as absent, bf16 and fp16 by name, others refused", "[unit][config]") {
  TrainConfig c;
  CHECK_FALSE(c.to_json().contains("precision"));  // an fp32 run's config.json is what it was before the key
  CHECK(c.precision_value() == ne::Precision::fp32);
  c.merge_json({{"precision", "fp32"}}, "fp32.json");
  CHECK_FALSE(c.to_json().contains("precision"));
  c.merge_json({{"precision", "bf16"}}, "bf16.json");
  CHECK(c.to_json().at("precision") == "bf16");
  CHECK(c.precision_value() == ne::Precision::bf16);
  TrainConfig back;
  back.merge_json(c.to_json(), "round trip");
  CHECK(back.precision_value() == ne::Precision::bf16);
  CHECK_THROWS_WITH(c.merge_json({{"precision", "int8"}}, "bad.json"), Catch::Contains("valid: fp32, bf16, fp16"));
  TrainConfig f16;
  f16.dataset = "d";
  f16.merge_json({{"precision", "fp16"}}, "fp16.json");
  CHECK_THROWS_WITH(f16.validate(), Catch::Contains("CUDA devices only"));
}
