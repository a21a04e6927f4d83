#pragma once
// Two `train` runs on one tiny synthetic dataset (4 classes, 1 person, 50% noise) that differ only
// in the flags each adds, for tests that an option changes nothing it must not change.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include "models/checkpoint_io.h"
#include "test_util.h"

namespace ne::test {

struct TrainedTwice {
  std::filesystem::path dir;
  RunResult plain, with;  // the runs <dir>/plain and <dir>/with
};

// `flags`: shared by both runs; `with_flags`: the second run's own; the runs live in `dir`.
inline TrainedTwice train_twice(const TempDir& dir, const std::string& flags, const std::string& with_flags) {
  const auto ds = synth_dataset("--classes 4 --subjects 4 --views 2 --reps 6 --frames 32 --min-length 24 "
                                "--max-length 32 --persons 1 --distractor-prob 0");
  TrainedTwice t{dir.path, {}, {}};
  const std::string common = "train --threads 1 --dataset " + ds + " --noise 0.5 --base-channels 8 --window 16 "
                             "--batch-size 16 --out " + dir.path.string() + " " + flags;
  t.plain = run_cli(common + " --name plain");
  INFO(t.plain.output);
  REQUIRE(t.plain.code == 0);
  t.with = run_cli(common + " --name with " + with_flags);
  INFO(t.with.output);
  REQUIRE(t.with.code == 0);
  return t;
}

// The two runs handed on bit-identical expert weights.
inline void require_same_expert(const TrainedTwice& t) {
  auto ma = models::load_classifier(t.dir / "plain/expert.pt", torch::kCPU).second;
  auto mb = models::load_classifier(t.dir / "with/expert.pt", torch::kCPU).second;
  auto pb = mb->named_parameters(true);
  for (auto& p : ma->named_parameters(true)) {
    INFO(p.key());
    REQUIRE(torch::equal(p.value(), pb[p.key()]));
  }
}

}  // namespace ne::test
