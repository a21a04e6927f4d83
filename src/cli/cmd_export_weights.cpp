// noiseerasar export-weights --ckpt CKPT --out model.pt: writes the state dict in torch.save's
// zip format, loadable with model.load_state_dict(torch.load(path)) into the official module.
#include <torch/torch.h>

#include "cli/command.h"
#include "common/error.h"
#include "common/log.h"
#include "models/checkpoint_io.h"
#include "models/state_dict.h"
#include "models/torch_zip.h"

namespace ne::cli {
namespace {

int run_export(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Export a checkpoint as a PyTorch state dict (torch.load-able)");
  opts.add_options()("ckpt", "noiseerasar checkpoint", cxxopts::value<std::string>())(
      "out", "PyTorch .pt to write", cxxopts::value<std::string>());
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("ckpt") && r.count("out"), ConfigError, "--ckpt and --out are required");
  auto [spec, model] = models::load_classifier(r["ckpt"].as<std::string>(), torch::kCPU);
  auto sd = models::classifier_state_dict(*model);
  models::write_torch_state_dict(r["out"].as<std::string>(), sd);
  NE_LOG_INFO("[export] {} tensors ({}) -> {}", sd.size(), models::backbone_name(spec.backbone), r["out"].as<std::string>());
  return 0;
}

NE_COMMAND("export-weights", "export a checkpoint as a PyTorch state dict (.pt)", run_export);

}  // namespace
}  // namespace ne::cli
