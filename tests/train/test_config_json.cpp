// TrainConfig JSON: strict keys, round trip.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <set>

#include "test_util.h"

#include "common/error.h"
#include "train/config.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "train/pipeline/ensemble.h"
#include "train/pipeline/stage_runner.h"
#include "train/engine/evaluator.h"
#include "train/engine/lr_schedule.h"
#include "train/methods/coteach.h"
#include "train/select/selector.h"
#include "train/engine/val_split.h"

using namespace ne;
using namespace ne::train;

TEST_CASE("config JSON is strict and round-trips", "[unit][config]") {
  TrainConfig c;
  c.dataset = "x";
  TrainConfig d;
  d.merge_json(c.to_json(), "t");
  REQUIRE(d.to_json() == c.to_json());
  REQUIRE_THROWS_WITH(d.merge_json({{"epoch", 3}}, "cfg.json"), Catch::Contains("unknown key 'epoch'"));
  // the nearest valid key is suggested
  REQUIRE_THROWS_WITH(d.merge_json({{"epoch", 3}}, "cfg.json"), Catch::Contains("did you mean 'epochs'?"));
  REQUIRE_THROWS_WITH(d.merge_json({{"optim", {{"lr", "fast"}}}}, "cfg.json"), Catch::Contains("wrong type"));
  REQUIRE_THROWS_WITH(d.merge_json({{"optim", {{"l", 0.1}}}}, "cfg.json"), Catch::Contains("cfg.json: optim: unknown key 'l'"));
  // enumerations are parsed at the boundary: an unknown name is an error naming the key and the valid names
  REQUIRE_THROWS_WITH(d.merge_json({{"method", {{"name", "mixup"}}}}, "cfg.json"),
                      Catch::Contains("cfg.json: method: key 'name': unknown method 'mixup' (valid: ce, coteach, sop, moco)"));
  REQUIRE_THROWS_WITH(d.merge_json({{"expert_checkpoint", "best"}}, "cfg.json"), Catch::Contains("valid: best-val, last"));
  d.merge_json({{"method", {{"name", "coteach"}}}, {"schedule", {{"kind", "cosine"}}}}, "cfg.json");
  REQUIRE(d.method.name == MethodKind::coteach);
  REQUIRE(d.schedule.kind == ScheduleKind::cosine);
  REQUIRE(d.to_json()["method"]["name"] == "coteach");
}
