#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>

#include "models/checkpoint_io.h"
#include "models/factory.h"
#include "test_util.h"
#include "train/methods/moe.h"

using namespace ne;
using namespace ne::train;

namespace {
// Parameters and buffers of the three experts inside the MoE, copied.
std::vector<torch::Tensor> expert_state(MoeMethod& m) {
  std::vector<torch::Tensor> v;
  auto& moe = dynamic_cast<models::MoEImpl&>(m.net_module(0));
  for (auto& e : moe.experts) {
    for (auto& p : e->named_parameters(true)) v.push_back(p.value().detach().clone());
    for (auto& b : e->named_buffers(true)) v.push_back(b.value().detach().clone());
  }
  return v;
}
// Three experts of `spec` (seeds seed0, seed0 + 1, seed0 + 2) as dir/{joint,bone,motion}.pt, set in mc.
void save_experts(const test::TempDir& dir, const models::ModelSpec& spec, int seed0, MoeConfig& mc) {
  const char* names[3] = {"joint", "bone", "motion"};
  for (int k = 0; k < 3; ++k) {
    torch::manual_seed(seed0 + k);
    auto net = models::make_classifier(spec);
    models::save_classifier(dir / (std::string(names[k]) + ".pt"), spec, *net);
  }
  mc.experts = {{data::Modality::joint, dir / "joint.pt"},
                {data::Modality::bone, dir / "bone.pt"},
                {data::Modality::motion, dir / "motion.pt"}};
}
// A width-8, single-person NW-UCLA-layout classifier spec.
models::ModelSpec moe_spec(int classes, int channels) {
  models::ModelSpec spec;
  spec.base_channels = 8;
  spec.num_classes = classes;
  spec.persons = 1;
  spec.in_channels = channels;
  spec.layout = ucla20_layout();
  return spec;
}

// A MoeConfig over three saved experts of `spec` (seeds seed0..seed0 + 2), gate width 8.
MoeConfig tiny_moe(const test::TempDir& dir, const models::ModelSpec& spec, int seed0) {
  MoeConfig mc;
  save_experts(dir, spec, seed0, mc);
  mc.gate_base_channels = 8;
  return mc;
}

// tiny_moe with the experts trained and no gate dropout: a deterministic forward, so the logits
// a probe computes in training mode are those of a training step from the same start.
MoeConfig unfrozen_moe(const test::TempDir& dir, const models::ModelSpec& spec, int seed0) {
  auto mc = tiny_moe(dir, spec, seed0);
  mc.gate_dropout = 0;
  mc.unfreeze_experts = true;
  return mc;
}
// The fused logits of a fresh MoeMethod of mc on b, in training mode, without a step.
torch::Tensor probe_logits(const MoeConfig& mc, const TrainConfig& cfg, const models::ModelSpec& spec,
                           const data::Batch& b) {
  MoeMethod probe(mc, cfg, spec.layout, 1, torch::kCPU);
  probe.set_train(true);
  torch::NoGradGuard ng;
  return probe.predict(b, 0);
}

// One training step of a fresh MoeMethod of mc on b at lr: the step's statistics and the MoE's
// parameters after it.
std::pair<StepStats, std::vector<torch::Tensor>> one_step(const MoeConfig& mc, const TrainConfig& cfg,
                                                          const models::ModelSpec& spec, const data::Batch& b,
                                                          double lr) {
  MoeMethod m(mc, cfg, spec.layout, 1, torch::kCPU);
  m.set_train(true);
  m.begin_epoch(EpochPlan{0, lr, 0.9});
  const auto st = m.train_step(b, 0);
  REQUIRE_FALSE(st.skipped);
  std::vector<torch::Tensor> v;
  for (auto& p : m.net_module(0).named_parameters(true)) v.push_back(p.value().detach().clone());
  return {st, v};
}

// A batch of random joint/bone/motion inputs (N = labels.size(), 12 frames) with these labels.
data::Batch random_batch(int channels, const std::vector<std::int64_t>& labels) {
  const auto n = static_cast<std::int64_t>(labels.size());
  data::Batch b;
  for (int k = 0; k < 3; ++k) b.x.push_back(torch::randn({n, channels, 12, 20, 1}));
  b.y = torch::tensor(labels, torch::kLong);
  b.y_true = b.y.clone();
  b.index = torch::arange(n, torch::kLong);
  return b;
}
}  // namespace

TEST_CASE("moe.unfreeze_experts: experts change when on, stay bit-identical when off", "[unit][moe]") {
  test::TempDir dir("ne-moe-unfreeze");
  const auto spec = moe_spec(4, 3);
  auto mc = tiny_moe(dir, spec, 10);
  TrainConfig cfg;
  cfg.optim.lr = 0.05;
  torch::manual_seed(5);
  const auto b = random_batch(3, {0, 1, 2, 3, 0, 1});
  for (bool unfreeze : {false, true}) {
    mc.unfreeze_experts = unfreeze;
    MoeMethod m(mc, cfg, spec.layout, 1, torch::kCPU);
    const auto before = expert_state(m);
    m.set_train(true);
    m.begin_epoch(EpochPlan{0, 0.05, 0.9});
    for (int s = 0; s < 2; ++s) m.train_step(b, 0);
    const auto after = expert_state(m);
    REQUIRE(before.size() == after.size());
    std::size_t changed = 0;
    for (std::size_t i = 0; i < before.size(); ++i) changed += !torch::equal(before[i], after[i]);
    INFO("unfreeze " << unfreeze << ": " << changed << " of " << before.size() << " expert tensors changed");
    if (unfreeze) {
      // every expert's classifier weights and BatchNorm statistics move
      REQUIRE(changed > before.size() / 2);
    } else {
      REQUIRE(changed == 0);
    }
  }
}

TEST_CASE("MoE with the gate and joint expert beside the bone and motion experts on two threads: the same weights",
          "[unit][moe][parallel]") {
  test::TempDir dir("ne-moe-parallel");
  const auto spec = moe_spec(4, 3);
  MoeConfig mc;
  save_experts(dir, spec, 20, mc);
  mc.gate_base_channels = 8;
  mc.gate_dropout = 0.1;  // the gate draws random numbers: on the worker thread, the only one drawing
  TrainConfig cfg;
  cfg.optim.lr = 0.05;
  torch::manual_seed(6);
  const auto b = random_batch(3, {0, 1, 2, 3, 0, 1, 2, 3});
  for (bool unfreeze : {true, false}) {
    INFO("unfreeze " << unfreeze);
    mc.unfreeze_experts = unfreeze;
    std::vector<std::vector<torch::Tensor>> states;
    for (bool parallel : {false, true}) {
      MoeMethod m(mc, cfg, spec.layout, 1, torch::kCPU);
      REQUIRE(m.set_parallel_nets(parallel));
      torch::manual_seed(11);
      m.set_train(true);
      m.begin_epoch(EpochPlan{0, 0.05, 0.9});
      for (int s = 0; s < 3; ++s) REQUIRE_FALSE(m.train_step(b, 0).skipped);
      std::vector<torch::Tensor> st;
      for (auto& p : m.net_module(0).named_parameters(true)) st.push_back(p.value().detach().clone());
      for (auto& q : m.net_module(0).named_buffers(true)) st.push_back(q.value().detach().clone());
      states.push_back(st);
    }
    REQUIRE(states[0].size() == states[1].size());
    REQUIRE(states[0].size() > 50);
    for (std::size_t i = 0; i < states[0].size(); ++i) {
      INFO("tensor " << i);
      REQUIRE(torch::equal(states[0][i], states[1][i]));
    }
  }
}

TEST_CASE("moe on 2-D skeletons: the gate takes 3 x 2 channels, trains, saves and loads", "[unit][moe]") {
  test::TempDir dir("ne-moe-2d");
  auto spec = moe_spec(3, 2);
  MoeConfig mc;
  save_experts(dir, spec, 20, mc);
  mc.gate_base_channels = 8;
  TrainConfig cfg;
  MoeMethod m(mc, cfg, spec.layout, 1, torch::kCPU);
  auto& moe = dynamic_cast<models::MoEImpl&>(m.net_module(0));
  REQUIRE(moe.gate->opt.in_channels == 6);
  torch::manual_seed(5);
  const auto b = random_batch(2, {0, 1, 2, 0});
  m.set_train(true);
  m.begin_epoch(EpochPlan{0, 0.05, 0.9});
  const auto s = m.train_step(b, 0);
  REQUIRE_FALSE(s.skipped);
  REQUIRE(std::isfinite(s.loss));
  m.set_train(false);
  const auto logits = m.predict(b, 0);
  m.export_net(0, dir / "moe.pt");
  auto back = load_moe(dir / "moe.pt", torch::kCPU);
  REQUIRE(back->gate->opt.in_channels == 6);
  torch::NoGradGuard ng;
  REQUIRE(torch::allclose(back->forward(b.x).logits, logits, 1e-5, 1e-6));

  // experts from datasets with different channel counts are refused, naming the files
  spec.in_channels = 3;
  models::save_classifier(dir / "motion3.pt", spec, *models::make_classifier(spec));
  mc.experts.set(data::Modality::motion, dir / "motion3.pt");
  REQUIRE_THROWS_WITH(MoeMethod(mc, cfg, spec.layout, 1, torch::kCPU),
                      Catch::Contains("motion3.pt") && Catch::Contains("one dataset"));
}

TEST_CASE("moe.forget_rate: the largest losses of a batch are forgotten, the rest train as before", "[unit][moe]") {
  test::TempDir dir("ne-moe-forget");
  const auto spec = moe_spec(4, 3);
  auto mc = unfrozen_moe(dir, spec, 30);
  TrainConfig cfg;
  cfg.optim.lr = 0.05;
  torch::manual_seed(7);
  const std::vector<std::int64_t> y = {0, 1, 2, 3, 0, 1, 2, 3};
  const auto b = random_batch(3, y);
  // the sample with the largest loss, and a label that makes it larger still
  std::int64_t worst = 0, worse_label = 0;
  {
    const auto logits = probe_logits(mc, cfg, spec, b);
    const auto ce = torch::nn::functional::cross_entropy(
        logits, b.y, torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kNone));
    worst = ce.argmax().item<std::int64_t>();
    worse_label = logits[worst].argmin().item<std::int64_t>();
    REQUIRE(worse_label != y[static_cast<std::size_t>(worst)]);
  }
  auto relabelled = b;
  relabelled.y = b.y.clone();
  relabelled.y[worst] = worse_label;
  auto params_after = [&](double forget, const data::Batch& batch) {
    auto c = mc;
    c.forget_rate = forget;
    const auto [st, v] = one_step(c, cfg, spec, batch, 0.05);
    REQUIRE(st.samples == 8);
    return std::make_pair(v, st.loss);
  };
  auto same = [](const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i)
      if (!torch::equal(a[i], b[i])) return false;
    return true;
  };
  // forget 0.25 keeps int(0.75 * 8) = 6: the worst sample's label does not reach the weights
  const auto [kept, loss_kept] = params_after(0.25, b);
  const auto [kept2, loss_kept2] = params_after(0.25, relabelled);
  CHECK(same(kept, kept2));
  CHECK(loss_kept2 > loss_kept);  // the reported loss is every sample's
  // without forgetting it does
  const auto [all, loss_all] = params_after(0.0, b);
  const auto [all2, loss_all2] = params_after(0.0, relabelled);
  CHECK_FALSE(same(all, all2));
  CHECK(loss_all == Approx(loss_kept));  // the same forward: the same reported loss
  CHECK_FALSE(same(kept, all));
  mc.forget_rate = 1.0;
  REQUIRE_THROWS_WITH(MoeMethod(mc, cfg, spec.layout, 1, torch::kCPU), Catch::Contains("moe.forget_rate"));
}

TEST_CASE("moe.noise_correction: the forward-corrected loss by hand, and 0 is cross-entropy", "[unit][moe]") {
  test::TempDir dir("ne-moe-fwdcorr");
  const auto spec = moe_spec(4, 3);
  auto mc = unfrozen_moe(dir, spec, 40);
  TrainConfig cfg;
  torch::manual_seed(9);
  const std::vector<std::int64_t> y = {0, 1, 2, 3, 3, 2, 1, 0};
  const auto b = random_batch(3, y);
  const auto p = torch::softmax(probe_logits(mc, cfg, spec, b).to(torch::kDouble), 1);
  auto step_loss = [&](double rho) {
    auto c = mc;
    c.noise_correction = rho;
    return one_step(c, cfg, spec, b, 0.01).first.loss;  // every sample's, summed
  };
  const double C = 4, rho = 0.3;
  double ce = 0, corrected = 0;
  for (std::int64_t i = 0; i < 8; ++i) {
    const double py = p[i][y[static_cast<std::size_t>(i)]].item<double>();
    ce += -std::log(py);
    const double q = rho / (C - 1) + py * (1 - rho * C / (C - 1));  // P(observed label) through symmetric noise
    corrected += -std::log(q);
  }
  CHECK(step_loss(0.0) == Approx(ce).epsilon(1e-5));
  CHECK(step_loss(rho) == Approx(corrected).epsilon(1e-5));
  // at (C - 1) / C the observed label carries nothing: refused, naming the option and the bound
  mc.noise_correction = 0.75;
  REQUIRE_THROWS_WITH(MoeMethod(mc, cfg, spec.layout, 1, torch::kCPU),
                      Catch::Contains("moe.noise_correction") && Catch::Contains("(C - 1) / C"));
  mc.noise_correction = 1.0;
  REQUIRE_THROWS_WITH(mc.validate(), Catch::Contains("moe.noise_correction"));
}
