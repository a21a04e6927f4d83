// SOP: the loss on a hand-computed example (values and gradient routing), per-sample parameters
// indexed by dataset position under shuffling, exact save/load, and --resume through the binary.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <set>
#include <sstream>

#include "common/error.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "models/checkpoint_io.h"
#include "train/engine/trainer.h"
#include "train/engine/loaders.h"
#include "train/engine/device.h"
#include "train/methods/factory.h"
#include "train/methods/sop.h"
#include "test_util.h"

using namespace ne;
using namespace ne::train;

namespace {
const test::TempDir& sop_dir() {
  static test::TempDir d("ne-sop");
  return d;
}
std::string sop_dataset() {
  return test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 4 --frames 48 --min-length 32 --max-length 48");
}
TrainConfig tiny_cfg(std::uint64_t seed = 1) {
  TrainConfig c;
  c.method.name = MethodKind::sop;
  c.model.base_channels = 8;
  c.data.window = 16;
  c.batch_size = 8;
  c.seed = seed;
  return c;
}
// A SOP method for cfg on ds and the first training batch of epoch 0 (the method in training mode).
struct SopAndBatch {
  std::unique_ptr<Method> method;
  SopMethod* sop = nullptr;
  data::Batch batch;
};
SopAndBatch sop_and_first_batch(const TrainConfig& cfg, const data::Dataset& ds) {
  SopAndBatch r;
  r.method = make_method(cfg, ds, torch::kCPU);
  r.sop = dynamic_cast<SopMethod*>(r.method.get());
  REQUIRE(r.sop != nullptr);
  data::Loader loader(ds.split("train"), ds.meta().layout, loader_options(cfg, /*train=*/true, {data::Modality::joint}));
  loader.start_epoch(0);
  auto b = loader.next();
  REQUIRE(b.has_value());
  r.batch = *b;
  r.method->set_train(true);
  return r;
}
}  // namespace

TEST_CASE("SOP loss: hand-computed values and which parameters get gradient", "[unit][sop]") {
  // K = 2, one sample labelled 0, logits (0, 0): p = (.5, .5); u = .5 -> U = (.25, 0); v = (., .5) -> V = (0, .25).
  // corrected p~ = (.75, .25) (already L1-normalised): CE = -log .75; hard prediction argmax = 0:
  // MSE = (1 + .25 - 0 - 1)^2 + (0 + 0 - .25 - 0)^2 = .125.
  auto y = torch::tensor({0}, torch::kLong);
  auto make = [] {
    return std::tuple{torch::zeros({1, 2}).requires_grad_(true), torch::full({1, 1}, 0.5f).requires_grad_(true),
                      torch::tensor({{0.3f, 0.5f}}).requires_grad_(true)};
  };
  {
    auto [f, u, v] = make();
    auto l = sop_loss(f, y, u, v, 0.0);
    REQUIRE(l.ce.item<double>() == Approx(-std::log(0.75)));
    REQUIRE(l.mse.item<double>() == Approx(0.125));
    REQUIRE(l.total.item<double>() == Approx(-std::log(0.75) + 0.125));
    l.ce.backward();
    // CE = -log(s0 + u^2) since the row sums to 1 for every f: dCE/df0 = -s0(1-s0)/.75, dCE/du = -2u/.75 * (1 - .75)
    REQUIRE(f.grad()[0][0].item<double>() == Approx(-0.25 / 0.75));
    REQUIRE(f.grad()[0][1].item<double>() == Approx(0.25 / 0.75));
    REQUIRE(u.grad().item<double>() == Approx(-(1 / 0.75 - 1.0) * 2 * 0.5));
    REQUIRE((!v.grad().defined() || v.grad().abs().sum().item<double>() == 0.0));  // V is stop-gradient in CE
  }
  {
    auto [f, u, v] = make();
    auto l = sop_loss(f, y, u, v, 0.0);
    l.mse.backward();
    REQUIRE((!f.grad().defined() || f.grad().abs().sum().item<double>() == 0.0));  // network: CE only
    REQUIRE(u.grad().item<double>() == Approx(2 * 0.25 * 2 * 0.5));                  // 2 U * 2u
    REQUIRE(v.grad()[0][0].item<double>() == 0.0);                                  // labelled entry masked
    REQUIRE(v.grad()[0][1].item<double>() == Approx(2 * -0.25 * -2 * 0.5));         // 2(-V) * (-2v)
  }
  {
    // class balance: avg p~ = (.75, .25) -> -(log .75 + log .25) / 2
    auto [f, u, v] = make();
    auto l = sop_loss(f, y, u, v, 0.1);
    REQUIRE(l.balance.item<double>() == Approx(-(std::log(0.75) + std::log(0.25)) / 2));
    REQUIRE(l.total.item<double>() == Approx(-std::log(0.75) + 0.125 + 0.1 * l.balance.item<double>()));
  }
  {
    // clamps: a huge u saturates U at 1 and the corrected prediction stays a distribution in [1e-4, 1]
    auto f = torch::tensor({{5.0f, -5.0f, 0.0f}}), yy = torch::tensor({1}, torch::kLong);
    auto l = sop_loss(f, yy, torch::full({1, 1}, 30.0f), torch::full({1, 3}, 30.0f), 0.0);
    REQUIRE(std::isfinite(l.ce.item<double>()));
    // U = (0,1,0), V = (1,0,1): p~ = clamp(p + U - V, 1e-4) -> the labelled class dominates
    REQUIRE(l.ce.item<double>() < 1e-3);
  }
}

TEST_CASE("SOP: u/v rows follow the dataset index under shuffling, save/load is exact", "[unit][sop]") {
  data::Dataset ds(sop_dataset());
  const auto& split = ds.split("train");
  auto cfg = tiny_cfg();
  auto m = make_method(cfg, ds, torch::kCPU);
  auto* sop = dynamic_cast<SopMethod*>(m.get());
  REQUIRE(sop != nullptr);
  REQUIRE(sop->u().sizes() == torch::IntArrayRef{split.size(), 1});
  REQUIRE(sop->v().sizes() == torch::IntArrayRef{split.size(), 4});
  REQUIRE(sop->u().abs().max().item<double>() < 1e-6);  // N(0, 1e-8)

  auto lo = loader_options(cfg, /*train=*/true, {data::Modality::joint});
  data::Loader loader(split, ds.meta().layout, lo);
  loader.start_epoch(3);
  auto u0 = sop->u().detach().clone(), v0 = sop->v().detach().clone();
  std::set<std::int64_t> seen;
  std::vector<std::int64_t> first;
  m->set_train(true);
  for (int s = 0; s < 2; ++s) {
    auto b = loader.next();
    REQUIRE(b.has_value());
    for (int i = 0; i < b->index.size(0); ++i) seen.insert(b->index[i].item<std::int64_t>());
    if (s == 0)
      for (int i = 0; i < b->index.size(0); ++i) first.push_back(b->index[i].item<std::int64_t>());
    m->train_step(*b, 0);
  }
  // shuffled: the first batch is not simply 0..B-1
  std::vector<std::int64_t> iota(first.size());
  std::iota(iota.begin(), iota.end(), 0);
  REQUIRE(first != iota);
  auto du = (sop->u().detach() - u0).abs().squeeze(1);
  auto dv = (sop->v().detach() - v0).abs();
  const auto& labels = split.labels();  // clean run: training labels = true labels
  for (std::int64_t i = 0; i < split.size(); ++i) {
    INFO("sample " << i);
    REQUIRE((du[i].item<float>() > 0) == (seen.count(i) > 0));  // exactly the visited rows move
    REQUIRE(dv[i][labels[i]].item<float>() == 0.0f);             // never the labelled entry of v
  }
  // save -> load into a method with another seed restores u, v exactly
  auto path = sop_dir() / "sop_state.pt";
  {
    torch::serialize::OutputArchive ar;
    m->save(ar);
    ar.save_to(path.string());
  }
  auto m2 = make_method(tiny_cfg(7), ds, torch::kCPU);
  auto* sop2 = dynamic_cast<SopMethod*>(m2.get());
  REQUIRE_FALSE(torch::equal(sop2->u(), sop->u()));
  torch::serialize::InputArchive in;
  in.load_from(path.string());
  m2->load(in);
  REQUIRE(torch::equal(sop2->u(), sop->u()));
  REQUIRE(torch::equal(sop2->v(), sop->v()));
}

TEST_CASE("SOP+ consistency: hand-computed KL, gradient only to the strong view", "[unit][sop]") {
  // weak logits (0, ln 3): p = (.25, .75); strong logits (0, 0): q = (.5, .5)
  // KL(p || q) = .25 ln(.25/.5) + .75 ln(.75/.5); d/d strong = q - p = (.25, -.25) (batch of 1)
  auto weak = torch::tensor({{0.f, static_cast<float>(std::log(3.0))}}).requires_grad_(true);
  auto strong = torch::zeros({1, 2}).requires_grad_(true);
  auto l = sop_consistency_loss(weak, strong);
  REQUIRE(l.item<double>() == Approx(0.25 * std::log(0.5) + 0.75 * std::log(1.5)).epsilon(1e-5));
  l.backward();
  REQUIRE_FALSE(weak.grad().defined());
  REQUIRE(strong.grad()[0][0].item<float>() == Approx(0.25f));
  REQUIRE(strong.grad()[0][1].item<float>() == Approx(-0.25f));
  REQUIRE(sop_consistency_loss(strong, strong).item<double>() == Approx(0.0).margin(1e-7));
}

TEST_CASE("SOP+: the loader's second view and a training step with it", "[unit][sop]") {
  data::Dataset ds(sop_dataset());
  const auto& split = ds.split("train");
  auto cfg = tiny_cfg();
  cfg.method.sop_consistency = 0.9;
  // the method asks for the second view (the loop names no method)
  auto method = make_method(cfg, ds, torch::kCPU);
  auto lo = loader_options(cfg, /*train=*/true, {data::Modality::joint, data::Modality::bone});
  REQUIRE_FALSE(lo.second_view);
  method->adjust_train_loader(lo);
  REQUIRE(lo.second_view);
  REQUIRE_FALSE(loader_options(cfg, /*train=*/false, {data::Modality::joint}).second_view);
  auto plain_opts = lo;
  plain_opts.second_view = false;
  lo.strong_joint_drop = 0.5;
  data::Loader loader(split, ds.meta().layout, lo), plain(split, ds.meta().layout, plain_opts);
  loader.start_epoch(1);
  plain.start_epoch(1);
  auto b = loader.next();
  auto p = plain.next();
  REQUIRE(b.has_value());
  REQUIRE(b->x2.size() == 2);
  REQUIRE(b->x2[0].sizes() == b->x[0].sizes());
  // the first view does not depend on whether a second one is drawn; the second one differs
  REQUIRE(torch::equal(b->x[0], p->x[0]));
  REQUIRE(torch::equal(b->index, p->index));
  REQUIRE_FALSE(torch::allclose(b->x2[0], b->x[0]));
  // joint dropout: some (sample, joint) pairs are zero over every channel, frame and person
  auto zero_joints = b->x2[0].abs().sum({1, 2, 4}).eq(0).sum().item<std::int64_t>();
  REQUIRE(zero_joints > 0);
  REQUIRE(b->x[0].abs().sum({1, 2, 4}).eq(0).sum().item<std::int64_t>() < zero_joints);
  // the method trains on both views; without the second view it says what is missing
  auto m = make_method(cfg, ds, torch::kCPU);
  m->set_train(true);
  auto st = m->train_step(*b, 0);
  REQUIRE(std::isfinite(st.loss));
  REQUIRE(st.samples == b->y.size(0));
  REQUIRE_THROWS_WITH(m->train_step(*p, 0), Catch::Contains("no second view"));
}

TEST_CASE("SOP: SIGKILL then --resume reproduces the uninterrupted run", "[e2e][sop][resume]") {
  const auto ds = sop_dataset();
  const auto out = (sop_dir() / "runs").string();
  const std::string common = " --dataset " + ds + " --noise 0.5 --method sop --base-channels 8 --window 16 "
                             "--batch-size 8 --epochs 3 --lr-u 1 --lr-v 10 --sop-balance 0.1 "
                             "--set schedule.warmup_epochs=1 --out " + out;
  auto a = test::run_cli("train" + common + " --name straight");
  INFO(a.output);
  REQUIRE(a.code == 0);
  // a checkpoint every 2 steps, killed after step 5: resumes mid-epoch with the saved u, v
  auto k = test::run_cli("train" + common + " --name killed --checkpoint-every 2 --abort-after-steps 5");
  REQUIRE(k.code == 128 + 9);
  auto r = test::run_cli("train" + common + " --name killed --checkpoint-every 2 --resume");
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE(r.output.find("resuming") != std::string::npos);
  auto ma = models::load_classifier(sop_dir() / "runs/straight/net0_last.pt", torch::kCPU).second;
  auto mb = models::load_classifier(sop_dir() / "runs/killed/net0_last.pt", torch::kCPU).second;
  auto pb = mb->named_parameters(true);
  for (auto& p : ma->named_parameters(true)) REQUIRE(torch::equal(p.value(), pb[p.key()]));
  // and the per-sample parameters in the final state are identical
  torch::serialize::InputArchive sa, sb;
  sa.load_from((sop_dir() / "runs/straight/state.pt").string());
  sb.load_from((sop_dir() / "runs/killed/state.pt").string());
  for (const char* key : {"sop_u", "sop_v"}) {
    torch::Tensor ta, tb;
    sa.read(key, ta, true);
    sb.read(key, tb, true);
    REQUIRE(torch::equal(ta, tb));
  }
}

TEST_CASE("SOP trains every backbone: one step moves u of the batch rows only", "[unit][sop]") {
  const auto backbone = GENERATE(as<std::string>{}, "ctrgcn", "stgcn", "hdgcn");
  INFO(backbone);
  data::Dataset ds(sop_dataset());
  auto cfg = tiny_cfg();
  cfg.model.backbone = models::parse_backbone(backbone);
  auto [m, sop, batch] = sop_and_first_batch(cfg, ds);
  const auto* b = &batch;
  auto u0 = sop->u().detach().clone();
  auto st = m->train_step(*b, 0);
  REQUIRE(std::isfinite(st.loss));
  auto moved = (sop->u().detach() - u0).abs().squeeze(1).gt(0);
  REQUIRE(moved.sum().item<std::int64_t>() == b->index.size(0));
  REQUIRE(moved.index_select(0, b->index).all().item<bool>());
}

TEST_CASE("SOP with method.warmup_epochs: u and v stay put during the warm-up, then learn", "[unit][sop]") {
  data::Dataset ds(sop_dataset());
  auto cfg = tiny_cfg();
  cfg.method.warmup_epochs = 1;
  auto [m, sop, batch] = sop_and_first_batch(cfg, ds);
  const auto* b = &batch;
  const auto u0 = sop->u().detach().clone(), v0 = sop->v().detach().clone();
  const auto w0 = m->net_module(0).parameters().at(0).detach().clone();
  for (int step = 0; step < 3; ++step) REQUIRE(std::isfinite(m->train_step(*b, /*epoch=*/0).loss));
  REQUIRE(torch::equal(sop->u(), u0));  // warm-up: the network alone learns
  REQUIRE(torch::equal(sop->v(), v0));
  REQUIRE_FALSE(torch::equal(m->net_module(0).parameters().at(0), w0));
  m->train_step(*b, /*epoch=*/1);  // after it, the batch's rows of u move (no gradient kept from the warm-up)
  auto moved = (sop->u().detach() - u0).abs().squeeze(1).gt(0);
  REQUIRE(moved.sum().item<std::int64_t>() == b->index.size(0));
  auto bad = tiny_cfg();
  bad.method.warmup_epochs = -1;
  REQUIRE_THROWS_WITH(make_method(bad, ds, torch::kCPU), Catch::Contains("warmup_epochs"));
}

TEST_CASE("tools/sop_u_report.py reads the u a SOP run saved, by name, as LibTorch reads it", "[e2e][sop][tools]") {
  if (std::system("python3 -c 'import pickle, zipfile' > /dev/null 2>&1") != 0) {
    WARN("python3 not found: tools/sop_u_report.py not checked");
    return;
  }
  const auto ds = std::filesystem::path(sop_dataset());
  const auto out = sop_dir() / "runs";
  // a large lr_u so that u^2 is far from 0 after 3 epochs (the report prints 3 decimals)
  auto t = test::run_cli("train --dataset " + ds.string() + " --noise 0.5 --method sop --base-channels 8 --window 16 "
                         "--batch-size 8 --epochs 3 --lr-u 1000 --lr-v 10 --set schedule.warmup_epochs=1 --out " +
                         out.string() + " --name ureport --quiet");
  INFO(t.output);
  REQUIRE(t.code == 0);
  const auto run = out / "ureport";
  const std::string labels = json::read_file(run / "config.json")["labels"].get<std::string>();
  torch::serialize::InputArchive ar;
  ar.load_from((run / "state.pt").string());
  torch::Tensor u;
  ar.read("sop_u", u, /*is_buffer=*/true);
  const auto truth = npy::load<std::int64_t>(ds / "train_label.npy");
  const auto noisy = npy::load<std::int64_t>(ds / "labels" / (labels + ".npy"));
  REQUIRE(static_cast<std::int64_t>(truth.size()) == u.size(0));
  auto u2 = (u.flatten() * u.flatten()).clamp(0, 1);
  double sum_clean = 0, sum_wrong = 0;
  std::int64_t n_clean = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const double v = u2[static_cast<std::int64_t>(i)].item<double>();
    if (noisy[i] == truth[i]) {
      sum_clean += v;
      ++n_clean;
    } else {
      sum_wrong += v;
    }
  }
  const double clean_mean = sum_clean / n_clean, wrong_mean = sum_wrong / (truth.size() - n_clean);
  REQUIRE(clean_mean + wrong_mean > 0.1);  // u grew: the comparison below is not between zeros
  const auto tool_path = std::filesystem::path(NE_TOOLS_DIR) / "sop_u_report.py";
  REQUIRE(std::filesystem::exists(tool_path));
  const std::string tool = tool_path.string();
  auto py = [&](const std::string& args) { return test::run_shell("python3 " + tool + " " + args); };
  auto rep = py(run.string() + " " + ds.string() + " " + labels);
  INFO(rep.output);
  REQUIRE(rep.code == 0);
  double all = -1, c = -1, w = -1;
  REQUIRE(std::sscanf(rep.output.c_str(), "mean u^2: all %lf, correctly labelled %lf, mislabelled %lf", &all, &c, &w) == 3);
  REQUIRE(c == Approx(clean_mean).margin(6e-4));
  REQUIRE(w == Approx(wrong_mean).margin(6e-4));
  // one row per class, their clean counts adding up to the correctly labelled samples
  std::int64_t rows = 0, counted = 0;
  std::istringstream lines(rep.output);
  for (std::string line; std::getline(lines, line);) {
    int k = 0, cnt = 0;
    if (std::sscanf(line.c_str(), "| %d | %d |", &k, &cnt) == 2) {
      ++rows;
      counted += cnt;
    }
  }
  REQUIRE(rows == 4);
  REQUIRE(counted == n_clean);
  // a stage without u (plain ce) is refused with the file named
  auto ce = test::run_cli("train --dataset " + ds.string() + " --noise 0.5 --base-channels 8 --window 16 --batch-size 8 "
                          "--epochs 1 --set schedule.warmup_epochs=1 --out " + out.string() + " --name ureport-ce --quiet");
  REQUIRE(ce.code == 0);
  auto bad = py((out / "ureport-ce").string() + " " + ds.string() + " " + labels);
  REQUIRE(bad.code != 0);
  REQUIRE_THAT(bad.output, Catch::Contains("no tensor named sop_u"));
}
