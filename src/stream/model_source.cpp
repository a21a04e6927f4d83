#include <torch/torch.h>

#include "stream/model_source.h"

#include "common/error.h"
#include "common/json_util.h"
#include "common/log.h"
#include "data/meta.h"
#include "data/per_modality.h"
#include "models/checkpoint_io.h"
#include "train/config.h"
#include "train/methods/moe.h"

namespace ne::stream {
namespace {

namespace sfs = std::filesystem;

// The training config stored at `path` (defaults when it is absent: a warning, unless every
// setting it would give is overridden).
train::TrainConfig read_config(const sfs::path& path, const nlohmann::json* section, const SourceOverrides& o) {
  train::TrainConfig cfg;
  if (section) {
    cfg.merge_json(*section, path.string());
  } else if (sfs::exists(path)) {
    cfg.merge_json(json::read_file(path), path.string());
  } else if (!(o.feeder && o.frames)) {
    NE_LOG_WARN("stream: no {} beside the checkpoint: feeder {}, {} frames, modality {} assumed (--feeder, --frames, "
                "--modality set them)", path.filename().string(), data::feeder_name(o.feeder.value_or(cfg.data.feeder)),
                o.frames.value_or(cfg.data.window), data::modality_name(o.modality.value_or(cfg.modality)));
  }
  if (o.feeder) cfg.data.feeder = *o.feeder;
  if (o.frames) cfg.data.window = *o.frames;
  if (o.modality) cfg.modality = *o.modality;
  NE_CHECK(cfg.data.window >= 2, ConfigError, "--frames must be >= 2, got {}", cfg.data.window);
  return cfg;
}

ViewOptions view_of(const train::TrainConfig& cfg) { return {cfg.data.feeder, cfg.data.window, cfg.data.test_p}; }

// The class names of the dataset (the override, else the config's when that folder exists).
std::vector<std::string> class_names(const train::TrainConfig& cfg, const SourceOverrides& o, int classes) {
  const sfs::path dir = o.dataset.empty() ? sfs::path(cfg.dataset) : sfs::path(o.dataset);
  if (!sfs::exists(dir / "meta.json")) {
    NE_CHECK(o.dataset.empty(), ConfigError, "--dataset {}: no meta.json there", o.dataset);
    return {};
  }
  auto meta = data::DatasetMeta::load(dir);
  NE_CHECK(meta.num_classes == classes, ConfigError, "{}: {} classes, the model has {}", dir.string(), meta.num_classes,
           classes);
  return meta.class_names;
}

}  // namespace

LoadedPredictor load_checkpoint_predictor(const sfs::path& ckpt, const SourceOverrides& o) {
  auto [spec, net] = models::load_classifier(ckpt, torch::kCPU);
  const auto config = ckpt.parent_path() / "config.json";
  const auto cfg = read_config(config, nullptr, o);
  StreamPredictor p(spec, net, cfg.modality, view_of(cfg));
  return {std::move(p), class_names(cfg, o, spec.num_classes), sfs::exists(config) ? config : sfs::path()};
}

LoadedPredictor load_moe_predictor(const sfs::path& run, const SourceOverrides& o) {
  NE_CHECK(!o.modality, ConfigError, "--modality: a CM-MoE reads its experts' modalities (joint, bone and motion)");
  const sfs::path ckpt = sfs::is_directory(run) ? run / "expert.pt" : run;
  const auto config = ckpt.parent_path() / "moe_config.json";
  NE_CHECK(sfs::exists(config), ConfigError, "{}: no moe_config.json (not a finished `moe` run directory?)",
           ckpt.parent_path().string());
  const auto stored = json::read_file(config);
  NE_CHECK(stored.contains("train"), ConfigError, "{}: no \"train\" section", config.string());
  const auto cfg = read_config(config, &stored["train"], o);
  auto moe = train::load_moe(ckpt, torch::kCPU);
  const auto spec = models::load_classifier(ckpt.parent_path() / ("expert_" + moe->names.at(0) + ".pt"), torch::kCPU).first;
  StreamPredictor p(spec, moe, view_of(cfg));
  return {std::move(p), class_names(cfg, o, spec.num_classes), config};
}

StreamPredictor random_predictor(const models::ModelSpec& spec, bool moe, int gate_width, const ViewOptions& view) {
  torch::manual_seed(1);
  if (!moe) return StreamPredictor(spec, models::make_classifier(spec), data::Modality::joint, view);
  models::GateOptions go;
  go.in_channels = static_cast<std::int64_t>(data::kStreams.size()) * spec.in_channels;
  go.num_joints = spec.layout.num_joints;
  go.persons = spec.persons;
  go.base_channels = gate_width;
  std::vector<models::Classifier> experts;
  std::vector<std::string> names;
  for (const auto m : data::kStreams) {
    experts.push_back(models::make_classifier(spec));
    names.emplace_back(data::modality_name(m));
  }
  auto m = models::MoE(std::move(experts), std::move(names), models::Gate(go, spec.layout));
  return StreamPredictor(spec, m, view);
}

}  // namespace ne::stream
