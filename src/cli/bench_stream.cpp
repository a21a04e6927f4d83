#include <torch/torch.h>

#include "cli/bench_stream.h"

#include <iostream>

#include "cli/model_options.h"
#include "common/allocator.h"
#include "common/error.h"
#include "common/precision.h"
#include "models/autocast.h"
#include "stream/model_source.h"
#include "stream/stream_bench.h"

namespace ne::cli {
namespace {

// The model flags, defaulting to the NW-UCLA shape (ucla20, 1 person, 10 classes) where not given.
models::ModelSpec ucla_spec_from(const cxxopts::ParseResult& r) {
  auto spec = model_spec_from(r);
  if (!r.count("layout")) spec.layout = ucla20_layout();
  if (!r.count("persons")) spec.persons = 1;
  if (!r.count("classes")) spec.num_classes = 10;
  spec.validate();
  return spec;
}

void print(const std::string& what, const stream::StreamBenchResult& b, const stream::StreamBenchOptions& o,
           const stream::StreamPredictor& p, bool as_json) {
  const auto& v = p.view();
  if (as_json) {
    auto j = b.to_json();
    j.update({{"model", what}, {"window", o.plan.window}, {"hop", o.plan.hop}, {"frames", v.frames},
              {"feeder", data::feeder_name(v.feeder)}, {"threads", torch::get_num_threads()},
              {"precision", precision_name(models::forward_precision())}});
    std::cout << j.dump() << std::endl;
    return;
  }
  std::cout << fmt::format("{:<34} {:>6} {:>9.2f} {:>9.2f} {:>9.2f} {:>9.2f} {:>10.1f}\n", what, b.windows, b.p50_ms,
                           b.p99_ms, b.mean_ms, b.max_ms, b.windows_per_s);
}

}  // namespace

void add_stream_bench_options(cxxopts::Options& opts) {
  opts.add_options("stream")("stream", "latency per window of `stream` (p50/p99/mean, windows/s) instead: a "
                                       "classifier and a three-expert CM-MoE of random weights, or --ckpt / --moe")(
      "window", "--stream: frames in the sliding window", cxxopts::value<int>()->default_value("64"))(
      "hop", "--stream: frames between two predictions", cxxopts::value<int>()->default_value("8"))(
      "windows", "--stream: timed windows", cxxopts::value<int>()->default_value("100"))(
      "feeder", "--stream, random weights: ntu | ucla", cxxopts::value<std::string>()->default_value("ucla"))(
      "gate-width", "--stream, random weights: the CM-MoE gate's base channels", cxxopts::value<int>()->default_value("64"))(
      "ckpt", "--stream: time this classifier checkpoint (its run's config.json beside it)", cxxopts::value<std::string>())(
      "moe", "--stream: time this CM-MoE run directory", cxxopts::value<std::string>());
}

int run_stream_bench_command(const cxxopts::ParseResult& r) {
  if (!r.count("threads")) torch::set_num_threads(1);  // as `stream`: one core unless told
  const std::string malloc_mode = r["malloc"].as<std::string>();
  NE_CHECK(malloc_mode == "default" || malloc_mode == "tuned", ConfigError, "--malloc must be default or tuned");
  if (malloc_mode == "tuned") apply_tuned_malloc();  // what `stream` runs with (main's tune_allocator)
  models::apply_precision(parse_precision(r["precision"].as<std::string>()), torch::kCPU);
  stream::StreamBenchOptions o;
  o.plan = {r["window"].as<int>(), r["hop"].as<int>(), 0};
  o.plan.validate();
  o.windows = r["windows"].as<int>();
  o.warmup = r.count("warmup") ? r["warmup"].as<int>() : 5;
  const bool as_json = r.count("json") > 0;
  std::vector<std::pair<std::string, stream::StreamPredictor>> models;
  if (r.count("ckpt")) models.emplace_back("checkpoint", stream::load_checkpoint_predictor(r["ckpt"].as<std::string>(), {}).predictor);
  if (r.count("moe")) models.emplace_back("CM-MoE run", stream::load_moe_predictor(r["moe"].as<std::string>(), {}).predictor);
  if (models.empty()) {
    const auto spec = ucla_spec_from(r);
    const stream::ViewOptions view{data::parse_feeder(r["feeder"].as<std::string>()), r["frames"].as<int>(), 0.95};
    const int gw = r["gate-width"].as<int>();
    const auto name = fmt::format("{} width {}", models::backbone_name(spec.backbone), spec.base_channels);
    models.emplace_back(name, stream::random_predictor(spec, false, 0, view));
    models.emplace_back(fmt::format("CM-MoE 3 x {} + gate {}", name, gw), stream::random_predictor(spec, true, gw, view));
  }
  if (!as_json)
    std::cout << fmt::format("stream latency per window | window {} hop {} | {} thread(s) | {}\n{:<34} {:>6} {:>9} {:>9} "
                             "{:>9} {:>9} {:>10}\n", o.plan.window, o.plan.hop, torch::get_num_threads(),
                             precision_name(models::forward_precision()), "model", "n", "p50 ms", "p99 ms", "mean ms",
                             "max ms", "windows/s");
  for (auto& [what, p] : models) print(what, stream::run_stream_bench(p, o), o, p, as_json);
  return 0;
}

}  // namespace ne::cli
