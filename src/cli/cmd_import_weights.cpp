// noiseerasar import-weights --backbone NAME --from model.pt --out ckpt: a state dict saved from
// Python with torch.save(model.state_dict(), path) -> a noiseerasar checkpoint.
#include <torch/torch.h>

#include <iostream>

#include "cli/command.h"
#include "cli/model_options.h"
#include "common/error.h"
#include "common/log.h"
#include "models/checkpoint_io.h"
#include "models/state_dict.h"
#include "models/torch_zip.h"

namespace ne::cli {
namespace {

int run_import(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Import official PyTorch weights (torch.save of a state_dict, zip format)");
  opts.add_options()("from", "PyTorch state dict (.pt)", cxxopts::value<std::string>())(
      "out", "noiseerasar checkpoint to write", cxxopts::value<std::string>());
  add_model_options(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("from") && r.count("out"), ConfigError, "--from and --out are required");
  auto spec = model_spec_from(r);
  auto model = models::make_classifier(spec);
  const std::string from = r["from"].as<std::string>();
  auto sd = models::read_torch_state_dict(from);
  models::load_classifier_state(*model, sd, from);
  models::save_classifier(r["out"].as<std::string>(), spec, *model);
  NE_LOG_INFO("[import] {} tensors from {} -> {} ({})", sd.size(), from, r["out"].as<std::string>(), models::backbone_name(spec.backbone));
  return 0;
}

NE_COMMAND("import-weights", "import official PyTorch weights into a noiseerasar checkpoint", run_import);

}  // namespace
}  // namespace ne::cli
