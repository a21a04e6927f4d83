// noiseerasar noise --dataset DIR --type symmetric|asymmetric|instance --ratio R --seed N --name NAME
// Writes DIR/labels/NAME.npy (int64 noisy training labels) and DIR/labels/NAME.json (report).
#include <iostream>

#include "cli/command.h"
#include "common/error.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "noise/noise.h"
#include "train/pipeline/noise_labels.h"

namespace ne::cli {
namespace {

int run_noise(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Inject label noise into a dataset's training labels (test labels are never touched)");
  opts.add_options()("dataset", "dataset folder", cxxopts::value<std::string>())(
      "type", "symmetric | asymmetric | instance", cxxopts::value<std::string>())(
      "ratio", "noise ratio r in [0, 1]", cxxopts::value<double>())(
      "seed", "random seed", cxxopts::value<std::uint64_t>()->default_value("1"))(
      "name", "label-file name: writes labels/NAME.npy and NAME.json", cxxopts::value<std::string>())(
      "split", "split to corrupt", cxxopts::value<std::string>()->default_value("train"))(
      "variant", "symmetric: exact (floor(rN) flips to other classes) | uniform-all",
      cxxopts::value<std::string>()->default_value("exact"))(
      "partner-prob", "asymmetric: probability q of flipping to the partner class", cxxopts::value<double>()->default_value("0.6"))(
      "partners", "asymmetric: JSON file, a list or {\"class\": partner} (default: cyclic next class)",
      cxxopts::value<std::string>())(
      "from-confusion", "asymmetric: partners = most-confused class in these scores (.npy, N x K)",
      cxxopts::value<std::string>())(
      "confusion-split", "split the --from-confusion scores belong to", cxxopts::value<std::string>()->default_value("test"))(
      "instance-sd", "instance: sd of the per-sample flip rate", cxxopts::value<double>()->default_value("0.1"))(
      "report", "print the realised rate per class and the transition matrix");
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("dataset") && r.count("name"), ConfigError, "--dataset and --name are required");
  data::Dataset ds(r["dataset"].as<std::string>());
  const auto& meta = ds.meta();
  const std::string name = r["name"].as<std::string>(), split = r["split"].as<std::string>();
  NE_CHECK(split != "test", ConfigError, "refusing to corrupt the test split");
  data::noisy_label_path(ds.dir(), name);  // validates --name
  const auto& sp = ds.split(split);
  if (!r.count("type")) {  // report on an existing label file
    NE_CHECK(r.count("report"), ConfigError, "--type is required (or --report to describe an existing label file)");
    auto res = noise::summarise(sp.labels(), ds.noisy_labels(name, split), meta.num_classes);
    std::cout << noise::format_report(res, meta.class_names);
    return 0;
  }
  NE_CHECK(r.count("ratio"), ConfigError, "--ratio is required");
  noise::NoiseOptions o;
  o.type = noise::parse_noise_type(r["type"].as<std::string>());
  o.ratio = r["ratio"].as<double>();
  o.seed = r["seed"].as<std::uint64_t>();
  o.variant = r["variant"].as<std::string>();
  o.partner_prob = r["partner-prob"].as<double>();
  o.instance_sd = r["instance-sd"].as<double>();
  const bool asym = o.type == noise::NoiseType::asymmetric;
  NE_CHECK(asym || (!r.count("partners") && !r.count("from-confusion") && !r.count("partner-prob")), ConfigError,
           "--partners, --from-confusion and --partner-prob apply to --type asymmetric only");
  NE_CHECK(!(r.count("partners") && r.count("from-confusion")), ConfigError,
           "give --partners or --from-confusion, not both");
  NE_CHECK(o.type == noise::NoiseType::instance || !r.count("instance-sd"), ConfigError,
           "--instance-sd applies to --type instance only");
  NE_CHECK(o.type == noise::NoiseType::symmetric || !r.count("variant"), ConfigError,
           "--variant applies to --type symmetric only");
  if (r.count("partners")) o.partners = train::read_partner_map(r["partners"].as<std::string>(), meta.num_classes);
  if (r.count("from-confusion"))
    o.partners = train::partners_from_scores(r["from-confusion"].as<std::string>(), ds, r["confusion-split"].as<std::string>());
  auto report = train::write_noisy_labels(ds, o, name, split);
  std::cout << fmt::format("wrote {} ({} noise, ratio {}, seed {}): realised rate {:.4f}\n",
                           data::noisy_label_path(ds.dir(), name).string(), noise::noise_type_name(o.type), o.ratio,
                           o.seed, report["realised_rate"].get<double>());
  if (r.count("report"))
    std::cout << "\n"
              << noise::format_report(noise::summarise(sp.labels(), ds.noisy_labels(name, split), meta.num_classes),
                                      meta.class_names);
  return 0;
}

NE_COMMAND("noise", "inject label noise into the training labels (labels/NAME.npy)", run_noise);

}  // namespace
}  // namespace ne::cli
