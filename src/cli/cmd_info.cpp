// noiseerasar info --dataset DIR: classes, counts per class, frame statistics, joints, persons.
#include <algorithm>
#include <iostream>

#include "cli/command.h"
#include "common/error.h"
#include "data/dataset.h"
#include "data/stats.h"

namespace ne::cli {
namespace {

int run_info(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Summarise a dataset folder");
  opts.add_options()("dataset", "dataset folder", cxxopts::value<std::string>())(
      "label-file", "also summarise noisy labels labels/NAME.npy", cxxopts::value<std::string>())(
      "check", "scan every sample for NaN/Inf (reads the whole dataset)");
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("dataset"), ConfigError, "--dataset is required");
  data::Dataset ds(r["dataset"].as<std::string>());
  std::cout << data::format_summary(ds, r.count("check") > 0,
                                    r.count("label-file") ? r["label-file"].as<std::string>() : "");
  return 0;
}

NE_COMMAND("info", "summarise a dataset (classes, counts, frames, joints, persons)", run_info);

}  // namespace
}  // namespace ne::cli
