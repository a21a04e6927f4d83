// noiseerasar select: global sample selection with the three experts -> clean_indices.npy.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/dist_flags.h"
#include "dist/world.h"
#include "cli/train_flags.h"
#include "common/error.h"
#include "train/select/selector.h"

namespace ne::cli {
namespace {

int run_select(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Global sample selection: keep each expert's lowest-loss fraction, write the union");
  opts.add_options("selection")("joint", "joint expert checkpoint", cxxopts::value<std::string>())(
      "bone", "bone expert checkpoint", cxxopts::value<std::string>())(
      "motion", "motion expert checkpoint", cxxopts::value<std::string>())(
      "keep", "fraction kept per modality (default 1 - noise ratio)", cxxopts::value<double>())(
      "per-class", "keep that fraction of each noisy label's samples, not of all samples")(
      "select-out", "output folder for clean_indices.npy and select_report.json", cxxopts::value<std::string>());
  add_train_flags(opts);
  add_dist_flags(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  auto cfg = train_config_from_flags(r);
  init_distributed(r, cfg.device);
  train::SelectConfig sc;
  sc.modalities.clear();
  for (const char* m : {"joint", "bone", "motion"})
    if (r.count(m)) {
      sc.modalities.push_back(data::parse_modality(m));
      sc.experts.push_back(r[m].as<std::string>());
    }
  NE_CHECK(!sc.experts.empty(), ConfigError, "give at least one expert (--joint, --bone, --motion)");
  if (r.count("keep")) sc.keep = r["keep"].as<double>();
  sc.per_class = r.count("per-class") > 0;
  NE_CHECK(r.count("select-out"), ConfigError, "--select-out is required");
  sc.out_dir = r["select-out"].as<std::string>();
  auto resolved = cfg.to_json();
  nlohmann::json experts = nlohmann::json::object();
  for (std::size_t i = 0; i < sc.experts.size(); ++i) experts[data::modality_name(sc.modalities[i])] = sc.experts[i].string();
  resolved["select"] = {{"experts", experts}, {"keep", sc.keep}, {"per_class", sc.per_class}, {"select_out", sc.out_dir.string()}};
  if (dump_config_if_asked(r, resolved)) return 0;
  auto rep = train::Selector(cfg, sc).run();
  if (dist::is_writer()) std::cout << rep.dump(2) << std::endl;
  return 0;
}

NE_COMMAND("select", "global sample selection -> clean_indices.npy", run_select);

}  // namespace
}  // namespace ne::cli
