// noiseerasar select: global sample selection with the experts given (--joint, --bone, --motion) -> clean_indices.npy.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/dist_flags.h"
#include "dist/world.h"
#include "cli/train_flags.h"
#include "common/error.h"
#include "data/per_modality.h"
#include "train/select/selector.h"

namespace ne::cli {
namespace {

int run_select(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Global sample selection: keep each expert's lowest-loss fraction, write the union");
  for (const auto m : data::kStreams)  // --joint, --bone, --motion
    opts.add_options("selection")(data::modality_name(m), fmt::format("{} expert checkpoint", data::modality_name(m)),
                                  cxxopts::value<std::string>());
  opts.add_options("selection")(
      "keep", "fraction kept per modality (default 1 - noise ratio)", cxxopts::value<double>())(
      "per-class", "keep that fraction of each noisy label's samples, not of all samples")(
      "min-votes", "the clean set: the samples kept by at least N of the experts (1: their union, the paper)",
      cxxopts::value<int>()->default_value("1"))(
      "select-out", "output folder for clean_indices.npy and select_report.json", cxxopts::value<std::string>());
  add_train_flags(opts);
  add_dist_flags(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  auto cfg = train_config_from_flags(r);
  init_distributed(r, cfg.device);
  train::SelectConfig sc;
  data::PerModality<std::string> experts;  // the flags given
  for (const auto m : data::kStreams)
    if (r.count(data::modality_name(m))) experts.set(m, r[data::modality_name(m)].as<std::string>());
  for (const auto& [m, path] : experts) sc.experts.set(m, {path, {}});
  NE_CHECK(!sc.experts.empty(), ConfigError, "give at least one expert (--joint, --bone, --motion)");
  if (r.count("keep")) sc.keep = r["keep"].as<double>();
  sc.per_class = r.count("per-class") > 0;
  sc.min_votes = r["min-votes"].as<int>();
  NE_CHECK(r.count("select-out"), ConfigError, "--select-out is required");
  sc.out_dir = r["select-out"].as<std::string>();
  auto resolved = cfg.to_json();
  resolved["select"] = {{"experts", experts}, {"keep", sc.keep}, {"per_class", sc.per_class}, {"min_votes", sc.min_votes}, {"select_out", sc.out_dir.string()}};
  if (dump_config_if_asked(r, resolved)) return 0;
  auto rep = train::Selector(cfg, sc).run();
  if (dist::is_writer()) std::cout << rep.dump(2) << std::endl;
  return 0;
}

NE_COMMAND("select", "global sample selection -> clean_indices.npy", run_select);

}  // namespace
}  // namespace ne::cli
