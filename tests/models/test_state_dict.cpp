#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <fstream>
#include <sstream>

#include "common/error.h"
#include "models/checkpoint_io.h"
#include "models/factory.h"
#include "models/state_dict.h"
#include "test_util.h"

using namespace ne;
using namespace ne::models;

namespace {
std::string read(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
}  // namespace

TEST_CASE("state-dict names, shapes and order equal the official Python modules", "[unit][models][keys]") {
  auto b = GENERATE(as<std::string>{}, "ctrgcn", "stgcn", "hdgcn");
  ModelSpec s;
  s.backbone = parse_backbone(b);
  auto m = make_classifier(s);
  const std::string expected = read(std::string(NE_TEST_DATA) + "/models/" + b + "_ntu60_keys.txt");
  REQUIRE(!expected.empty());
  REQUIRE(describe(classifier_state_dict(*m)) == expected);
}

TEST_CASE("save/load round trip gives identical logits and keeps the spec", "[unit][models][checkpoint]") {
  auto b = GENERATE(as<std::string>{}, "ctrgcn", "stgcn", "hdgcn");
  test::TempDir dir("ne-ckpt");
  ModelSpec s;
  s.backbone = parse_backbone(b);
  s.base_channels = 8;
  s.num_classes = 6;
  s.layout = ucla20_layout();
  s.persons = 1;
  torch::manual_seed(5);
  auto m = make_classifier(s);
  // Touch the BN statistics so that buffers matter.
  {
    torch::NoGradGuard ng;
    m->train();
    m->forward(torch::randn({4, 3, 16, 20, 1}));
  }
  m->eval();
  auto x = torch::randn({2, 3, 16, 20, 1});
  torch::Tensor y0;
  {
    torch::NoGradGuard ng;
    y0 = m->forward(x);
  }
  save_classifier(dir / "m.pt", s, *m);
  REQUIRE(std::filesystem::exists(dir / "m.pt"));
  auto [s2, m2] = load_classifier(dir / "m.pt", torch::kCPU);
  CHECK(s2.to_json() == s.to_json());
  m2->eval();
  torch::NoGradGuard ng;
  REQUIRE(torch::equal(m2->forward(x), y0));
}

TEST_CASE("loading a state dict with wrong names or shapes names the keys", "[unit][models][checkpoint]") {
  ModelSpec s;
  s.base_channels = 8;
  auto m = make_classifier(s);
  auto sd = module_state_dict(*m);
  StateDict bad;
  for (auto& [k, v] : sd) {
    if (k == "fc.weight") continue;                                // missing
    if (k == "l1.gcn1.PA") bad.emplace_back(k, torch::zeros({3, 20, 20}));  // wrong shape
    else bad.emplace_back("module." + k, v);                        // DataParallel prefix is fine
  }
  bad.emplace_back("extra.weight", torch::zeros({1}));
  try {
    load_classifier_state(*m, bad, "x.pt");
    FAIL("no exception");
  } catch (const CheckpointError& e) {
    std::string msg = e.what();
    CHECK(msg.find("x.pt") != std::string::npos);
    CHECK(msg.find("missing keys: fc.weight") != std::string::npos);
    CHECK(msg.find("unexpected keys: extra.weight") != std::string::npos);
    CHECK(msg.find("l1.gcn1.PA: file [3, 20, 20] vs model [3, 25, 25]") != std::string::npos);
  }
  test::TempDir dir("ne-ckpt");
  CHECK_THROWS_AS(load_classifier(dir / "nope.pt", torch::kCPU), CheckpointError);
}

TEST_CASE("ModelSpec JSON is strict and round-trips", "[unit][models]") {
  ModelSpec s;
  s.backbone = Backbone::hdgcn;
  s.base_channels = 16;
  s.hdgcn_com = 2;
  auto j = s.to_json();
  CHECK(ModelSpec::from_json(j).to_json() == j);
  j["bogus"] = 1;
  CHECK_THROWS_AS(ModelSpec::from_json(j), ConfigError);
  CHECK_THROWS_AS(ModelSpec::from_json({{"backbone", "resnet"}}), ConfigError);
  CHECK(ModelSpec::from_json({{"layout", "ucla20"}}).layout.num_joints == 20);
}
