// noiseerasar synth --out DIR --seed N: the built-in synthetic NTU-layout dataset.
#include <iostream>

#include "cli/command.h"
#include "common/error.h"
#include "data/synth.h"

namespace ne::cli {
namespace {

int run_synth(int argc, char** argv) {
  data::SynthOptions d;
  cxxopts::Options opts(argv[0], "Generate the built-in synthetic skeleton dataset (NTU-25 layout, no download)");
  opts.add_options()("out", "output dataset folder", cxxopts::value<std::string>())(
      "seed", "random seed", cxxopts::value<std::uint64_t>()->default_value(std::to_string(d.seed)))(
      "benchmark", "xsub (split by subject) or xview (split by camera)", cxxopts::value<std::string>()->default_value(d.benchmark))(
      "classes", "number of action classes (2..16)", cxxopts::value<int>()->default_value(std::to_string(d.classes)))(
      "subjects", "number of performers", cxxopts::value<int>()->default_value(std::to_string(d.subjects)))(
      "views", "number of camera views", cxxopts::value<int>()->default_value(std::to_string(d.views)))(
      "reps", "repetitions per class, subject and view", cxxopts::value<int>()->default_value(std::to_string(d.reps)))(
      "frames", "stored frames T (zero-padded)", cxxopts::value<int>()->default_value(std::to_string(d.max_frames)))(
      "min-length", "shortest sequence", cxxopts::value<int>()->default_value(std::to_string(d.min_length)))(
      "max-length", "longest sequence", cxxopts::value<int>()->default_value(std::to_string(d.max_length)))(
      "jitter", "sensor noise sd (m)", cxxopts::value<double>()->default_value(std::to_string(d.jitter)))(
      "drop-prob", "per-frame drop probability", cxxopts::value<double>()->default_value(std::to_string(d.drop_prob)))(
      "distractor-prob", "probability of a weak second motion", cxxopts::value<double>()->default_value(std::to_string(d.distractor_prob)))(
      "fidget", "amplitude (rad) of random joint motion", cxxopts::value<double>()->default_value(std::to_string(d.fidget)))(
      "persons", "persons stored: 2 (NTU layout) or 1 (actor 1 only)", cxxopts::value<int>()->default_value("2"));
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("out"), ConfigError, "--out is required");
  d.seed = r["seed"].as<std::uint64_t>();
  d.benchmark = r["benchmark"].as<std::string>();
  d.classes = r["classes"].as<int>();
  d.subjects = r["subjects"].as<int>();
  d.views = r["views"].as<int>();
  d.reps = r["reps"].as<int>();
  d.max_frames = r["frames"].as<int>();
  d.min_length = r["min-length"].as<int>();
  d.max_length = r.count("max-length") ? r["max-length"].as<int>() : std::min(d.max_length, d.max_frames);
  d.jitter = r["jitter"].as<double>();
  d.drop_prob = r["drop-prob"].as<double>();
  d.distractor_prob = r["distractor-prob"].as<double>();
  d.fidget = r["fidget"].as<double>();
  d.persons = r["persons"].as<int>();
  auto [ntrain, ntest] = data::write_synth_dataset(d, r["out"].as<std::string>());
  std::cout << fmt::format("wrote {} ({} train / {} test samples, {} classes)\n", r["out"].as<std::string>(), ntrain,
                           ntest, d.classes);
  return 0;
}

NE_COMMAND("synth", "generate the built-in synthetic dataset (no download)", run_synth);

}  // namespace
}  // namespace ne::cli
