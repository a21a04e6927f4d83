// The summary's verdict (pipeline/verdict.h): the method whose model scores highest on the noisy
// validation split, whether NoiseEraSAR is below it, and whether the split can tell the top two
// apart (two standard errors).
#include <catch2/catch.hpp>

#include "train/pipeline/verdict.h"

using namespace ne::train;

namespace {
StageResult cand(const std::string& method, double acc, const std::string& ckpt) {
  StageResult r;
  r.candidate = method;
  r.val_acc = acc;
  r.expert = ckpt;
  return r;
}
}  // namespace

TEST_CASE("verdict: the best noisy-validation model, NoiseEraSAR below it said, resolution by two standard errors",
          "[unit][verdict]") {
  StageResults res;
  res["ce-joint"] = cand("ce", 0.60, "r/ce-joint/expert.pt");
  res["ce-pretrain-joint"] = cand("ce+pretrain", 0.60, "r/ce-pretrain-joint/expert.pt");
  res["moe"] = cand("noiseerasar", 0.45, "r/moe/expert.pt");
  res["select"] = StageResult{};  // no candidate
  const std::vector<std::string> order = {"ce-joint", "ce-pretrain-joint", "select", "moe"};
  auto v = pipeline_verdict(order, res, 100);
  REQUIRE(!v.is_null());
  CHECK(v["choice"] == "ce");  // a tie keeps the earlier (simpler) method
  CHECK(v["checkpoint"] == "r/ce-joint/expert.pt");
  CHECK(v["noiseerasar_below"] == true);
  CHECK(v["val_acc"].size() == 3);
  CHECK(v["runner_up"] == "ce+pretrain");
  CHECK(v["resolved"] == false);  // 0.60 vs 0.60
  const auto md = format_verdict_md(v);
  CHECK_THAT(md, Catch::Contains("**ce**") && Catch::Contains("NoiseEraSAR scores below it") &&
                     Catch::Contains("ce's lead over the runner-up ce+pretrain (0.000) is under two standard errors "
                                     "(0.139)") &&  // 2 sqrt(2 x 0.6 x 0.4 / 100)
                     Catch::Contains("cannot tell them apart"));

  // NoiseEraSAR ahead by 0.20 on 100 samples: 2 SE = 2 sqrt((0.8*0.2 + 0.6*0.4)/100) = 0.1265 < 0.20
  res["moe"] = cand("noiseerasar", 0.80, "r/moe/expert.pt");
  v = pipeline_verdict(order, res, 100);
  CHECK(v["choice"] == "noiseerasar");
  CHECK(v["noiseerasar_below"] == false);
  CHECK(v["resolved"] == true);
  CHECK_THAT(format_verdict_md(v), !Catch::Contains("below") && !Catch::Contains("cannot tell"));
  // ahead by 0.10 on the same 100 samples: under 0.1265, not resolved; on 400 samples (0.063) it is
  res["moe"] = cand("noiseerasar", 0.70, "r/moe/expert.pt");
  CHECK(pipeline_verdict(order, res, 100)["resolved"] == false);
  CHECK(pipeline_verdict(order, res, 400)["resolved"] == true);
  // fewer than two candidates: no verdict
  StageResults one;
  one["ce-joint"] = cand("ce", 0.5, "x");
  CHECK(pipeline_verdict({"ce-joint"}, one, 100).is_null());
}

TEST_CASE("verdict on a validation split under 100 samples compares and hands back every method's last epoch",
          "[unit][verdict]") {
  StageResults res;
  res["ce-joint"] = cand("ce", 0.50, "r/ce-joint/expert.pt");
  res["ce-joint"].val_acc_last = 0.40;
  res["ce-joint"].expert_last = "r/ce-joint/net0_last.pt";
  res["moe"] = cand("noiseerasar", 0.45, "r/moe/expert.pt");  // its best-val epoch: below ce's
  res["moe"].val_acc_last = 0.48;                             // its last epoch: above
  res["moe"].expert_last = "r/moe/net0_last.pt";
  const std::vector<std::string> order = {"ce-joint", "moe"};
  auto v = pipeline_verdict(order, res, 28);
  CHECK(v["epoch"] == "last");
  CHECK(v["choice"] == "noiseerasar");
  CHECK(v["checkpoint"] == "r/moe/net0_last.pt");
  CHECK(v["val_acc"]["ce"] == Approx(0.40));
  CHECK_THAT(format_verdict_md(v), Catch::Contains("(28 samples; under 100, too few to pick epochs, so every method's "
                                                   "last epoch)"));
  // from 100 samples on, each method's own (best-val) checkpoint
  v = pipeline_verdict(order, res, 100);
  CHECK(v["epoch"] == "selected");
  CHECK(v["choice"] == "ce");
  CHECK(v["checkpoint"] == "r/ce-joint/expert.pt");
}
