#include <catch2/catch.hpp>
#include <torch/torch.h>
#include <sstream>

#include "common/error.h"
#include "common/npy.h"
#include "models/checkpoint_io.h"
#include "models/factory.h"
#include "models/state_dict.h"
#include "models/torch_zip.h"
#include "test_util.h"

using namespace ne;
using namespace ne::models;

TEST_CASE("reads a torch.save zip written by Python's pickler (views, offsets, int64 scalar)", "[unit][torchzip]") {
  auto sd = read_torch_state_dict(std::string(NE_TEST_DATA) + "/models/pickle_fixture.pt");
  REQUIRE(sd.size() == 4);
  CHECK(sd[0].first == "module.a");
  CHECK(torch::equal(sd[0].second, torch::arange(6, torch::kFloat32).view({2, 3})));
  CHECK(torch::equal(sd[1].second, torch::arange(6, torch::kFloat32).view({2, 3}).t()));
  CHECK(torch::equal(sd[2].second, torch::tensor({4.0f, 5.0f})));
  CHECK(sd[3].second.dim() == 0);
  CHECK(sd[3].second.scalar_type() == torch::kLong);
  CHECK(sd[3].second.item<int64_t>() == 7);
}

TEST_CASE("export then import reproduces every tensor and the logits", "[unit][torchzip]") {
  test::TempDir dir("ne-tz");
  ModelSpec s;
  s.backbone = GENERATE(Backbone::ctrgcn, Backbone::hdgcn);
  s.base_channels = 8;
  torch::manual_seed(9);
  auto m = make_classifier(s);
  auto sd = classifier_state_dict(*m);
  write_torch_state_dict(dir / "w.pt", sd);
  auto back = read_torch_state_dict(dir / "w.pt");
  REQUIRE(back.size() == sd.size());
  for (size_t i = 0; i < sd.size(); ++i) {
    REQUIRE(back[i].first == sd[i].first);
    REQUIRE(torch::equal(back[i].second, sd[i].second));
  }
  torch::manual_seed(10);
  auto m2 = make_classifier(s);
  load_classifier_state(*m2, back, "w.pt");
  m->eval();
  m2->eval();
  torch::NoGradGuard ng;
  auto x = torch::randn({2, 3, 16, 25, 2});
  REQUIRE(torch::equal(m->forward(x), m2->forward(x)));
}

TEST_CASE("CLI: import-weights rejects a mismatched file naming the keys, export/import/predict/info work",
          "[smoke][cli][torchzip]") {
  test::TempDir dir("ne-cli");
  auto bad = test::run_cli("import-weights --backbone ctrgcn --from " + std::string(NE_TEST_DATA) +
                           "/models/pickle_fixture.pt --out " + (dir / "x.ckpt").string());
  CHECK(bad.code == 1);
  CHECK(bad.output.find("unexpected keys: a, b, c, n") != std::string::npos);
  CHECK(bad.output.find("missing keys: data_bn.weight") != std::string::npos);

  ModelSpec s;
  s.base_channels = 8;
  s.num_classes = 4;
  auto m = make_classifier(s);
  save_classifier(dir / "m.ckpt", s, *m);
  auto ex = test::run_cli("export-weights --ckpt " + (dir / "m.ckpt").string() + " --out " + (dir / "m.pt").string());
  REQUIRE(ex.code == 0);
  auto im = test::run_cli("import-weights --backbone ctrgcn --classes 4 --width 8 --from " + (dir / "m.pt").string() +
                          " --out " + (dir / "m2.ckpt").string());
  REQUIRE(im.code == 0);
  auto x = torch::randn({3, 3, 16, 25, 2});
  npy::save<float>(dir / "x.npy", {3, 3, 16, 25, 2}, x.data_ptr<float>());
  auto pr = test::run_cli("predict --ckpt " + (dir / "m2.ckpt").string() + " --input " + (dir / "x.npy").string() +
                          " --out " + (dir / "y.npy").string() + " --probs");
  REQUIRE(pr.code == 0);
  std::vector<int64_t> shape;
  auto y = npy::load<float>(dir / "y.npy", &shape);
  REQUIRE(shape == std::vector<int64_t>{3, 4});
  m->eval();
  torch::NoGradGuard ng;
  auto expect = torch::softmax(m->forward(x), 1);
  REQUIRE(torch::allclose(torch::from_blob(y.data(), {3, 4}), expect, 1e-5, 1e-6));
  auto info = test::run_cli("info --backbone ctrgcn --classes 120");
  REQUIRE(info.code == 0);
  CHECK(info.output.find("parameters: 1462092") != std::string::npos);
}

TEST_CASE("hostile torch.save zips are CheckpointErrors naming the file and the fault", "[unit][torchzip][hostile]") {
  // written by tests/data/models/make_hostile.py; each is also a seed of the torch_zip fuzz target
  const std::string dir = std::string(NE_TEST_DATA) + "/models/hostile/";
  auto sd = read_torch_state_dict(dir + "valid.pt");
  REQUIRE(sd.size() == 1);
  CHECK(torch::equal(sd[0].second, torch::tensor({1.0f, 2.0f, 3.0f})));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"view_past_storage.pt", "reaches element 3 of its 3"},
      {"offset_past_storage.pt", "reaches element 3 of its 3"},
      {"negative_size.pt", "not an integer in [0, 2^40]"},
      {"storage_size_mismatch.pt", "storage 0 has 12 bytes, expected 4 elements"},
      {"memo_before_set.pt", "memo entry 5 used before it was set"},
      {"huge_string.pt", "truncated pickle"},
      {"self_cycle.pt", "entry 'x' is not a tensor"},
      {"stack_underflow.pt", "pickle stack underflow"},
      {"huge_entry.pt", "declares 2147483647 bytes"},
  };
  for (const auto& [file, message] : cases) {
    INFO(file);
    try {
      read_torch_state_dict(dir + file);
      FAIL("no error");
    } catch (const CheckpointError& e) {
      CHECK_THAT(e.what(), Catch::Contains(file) && Catch::Contains(message));
    }
  }
}

TEST_CASE("tools/read_torch_zip.py reads what export-weights wrote, and refuses the hostile zips", "[smoke][torchzip][tools]") {
  if (test::run_shell("python3 -c 'import pickle, zipfile'").code != 0) {
    WARN("python3 not found: tools/read_torch_zip.py not checked");
    return;
  }
  const std::string tool = "python3 " + std::string(NE_TOOLS_DIR) + "/read_torch_zip.py ";
  test::TempDir dir("ne-tzpy");
  ModelSpec s;
  s.base_channels = 8;
  s.num_classes = 4;
  torch::manual_seed(3);
  auto m = make_classifier(s);
  save_classifier(dir / "m.ckpt", s, *m);
  REQUIRE(test::run_cli("export-weights --ckpt " + (dir / "m.ckpt").string() + " --out " + (dir / "m.pt").string()).code == 0);
  const auto r = test::run_shell(tool + (dir / "m.pt").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  // one line "name storage [shape] sum" per entry, in the state dict's order, sums as LibTorch's
  const auto sd = classifier_state_dict(*m);
  std::istringstream lines(r.output);
  std::size_t i = 0;
  for (std::string line; std::getline(lines, line); ++i) {
    REQUIRE(i < sd.size());
    std::istringstream f(line);
    std::string name, storage;
    f >> name >> storage;
    CHECK(name == sd[i].first);
    const auto& t = sd[i].second;
    CHECK(storage == (t.scalar_type() == torch::kLong ? "LongStorage" : "FloatStorage"));
    const auto close = line.rfind(']');
    REQUIRE(close != std::string::npos);
    std::string shape = "[";
    for (int64_t d = 0; d < t.dim(); ++d) shape += (d ? ", " : "") + std::to_string(t.size(d));
    CHECK(line.substr(line.find('['), close - line.find('[') + 1) == shape + "]");
    const double sum = std::stod(line.substr(close + 1));
    CHECK(sum == Approx(t.to(torch::kDouble).sum().item<double>()).epsilon(1e-5).margin(1e-4));
  }
  CHECK(i == sd.size());
  // the hostile fixtures: an error naming the file and the fault, no traceback
  const std::string hostile = std::string(NE_TEST_DATA) + "/models/hostile/";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"view_past_storage.pt", "reaches element 3 of its 3"},
      {"offset_past_storage.pt", "reaches element 3 of its 3"},
      {"negative_size.pt", "bad offset, size or stride"},
      {"storage_size_mismatch.pt", "storage 0 has 12 bytes, expected 4 elements"},
      {"stack_underflow.pt", "unreadable data.pkl"},
      {"huge_string.pt", "unreadable data.pkl"},
  };
  for (const auto& [file, message] : cases) {
    const auto b = test::run_shell(tool + hostile + file);
    INFO(file << ": " << b.output);
    CHECK(b.code == 1);
    CHECK_THAT(b.output, Catch::Contains(file) && Catch::Contains(message));
    CHECK_THAT(b.output, !Catch::Contains("Traceback"));
  }
}
