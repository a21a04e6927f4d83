// noiseerasar info --dataset DIR: classes, counts per class, frame statistics, joints, persons.
// noiseerasar info --backbone NAME [--classes K] [--dataset DIR]: parameters and analytic MACs.
#include <torch/torch.h>

#include <algorithm>
#include <iostream>

#include "cli/command.h"
#include "cli/model_options.h"
#include "common/error.h"
#include "data/dataset.h"
#include "data/stats.h"
#include "models/factory.h"

namespace ne::cli {
namespace {

int model_info(const cxxopts::ParseResult& r) {
  auto spec = model_spec_from(r);
  if (r.count("dataset")) {  // graph, persons, channels (and classes unless given) from the dataset
    data::Dataset ds(r["dataset"].as<std::string>());
    const auto& m = ds.meta();
    spec.layout = m.layout;
    spec.persons = m.persons;
    spec.in_channels = m.channels;
    if (!r.count("classes")) spec.num_classes = m.num_classes;
    spec.validate();
  }
  const int frames = r["frames"].as<int>();
  NE_CHECK(frames >= 4, ConfigError, "--frames must be >= 4, got {}", frames);
  auto model = models::make_classifier(spec);
  const int64_t macs = models::macs_per_sample(*model, spec, frames);
  std::cout << "backbone: " << models::backbone_name(spec.backbone) << "\n"
            << "graph: " << spec.layout.name << " (V=" << spec.layout.num_joints << "), persons: " << spec.persons
            << ", in_channels: " << spec.in_channels << ", classes: " << spec.num_classes
            << ", width: " << spec.base_channels << "\n"
            << "parameters: " << models::count_parameters(*model) << "\n"
            << fmt::format("MACs per sample: {} ({:.3f} G, T={}, M={})\n", macs, macs / 1e9, frames, spec.persons);
  return 0;
}

int run_info(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Summarise a dataset folder");
  opts.add_options()("dataset", "dataset folder", cxxopts::value<std::string>())(
      "label-file", "also summarise noisy labels labels/NAME.npy", cxxopts::value<std::string>())(
      "check", "scan every sample for NaN/Inf (reads the whole dataset)")(
      "frames", "window T for the MAC count (with --backbone)", cxxopts::value<int>()->default_value("64"));
  add_model_options(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  if (r.count("backbone")) return model_info(r);
  NE_CHECK(r.count("dataset"), ConfigError, "--dataset is required");
  data::Dataset ds(r["dataset"].as<std::string>());
  std::cout << data::format_summary(ds, r.count("check") > 0,
                                    r.count("label-file") ? r["label-file"].as<std::string>() : "");
  return 0;
}

NE_COMMAND("info", "summarise a dataset (classes, counts, frames, joints, persons)", run_info);

}  // namespace
}  // namespace ne::cli
