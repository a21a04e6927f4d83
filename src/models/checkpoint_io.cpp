#include "models/checkpoint_io.h"

#include <sstream>

#include <torch/torch.h>

#include <unistd.h>

#include "common/error.h"
#include "common/fs.h"
#include "models/state_dict.h"

namespace ne::models {

void save_classifier(const std::filesystem::path& path, const ModelSpec& spec, ClassifierImpl& model) {
  torch::serialize::OutputArchive ar;
  nlohmann::json meta = {{"format_version", kCheckpointFormatVersion}, {"kind", "noiseerasar-classifier"}, {"spec", spec.to_json()}};
  ar.write("__noiseerasar_meta__", c10::IValue(meta.dump()));
  for (auto& [k, v] : module_state_dict(model)) ar.write(k, v.detach().to(torch::kCPU), /*is_buffer=*/!v.requires_grad());
  save_archive_atomic(ar, path);
}

void save_archive_atomic(torch::serialize::OutputArchive& ar, const std::filesystem::path& path) {
  std::ostringstream os;
  try {
    ar.save_to(os);
  } catch (const c10::Error& e) {
    throw CheckpointError(fmt::format("{}: cannot serialise checkpoint: {}", path.string(), e.what_without_backtrace()));
  }
  fs::write_text_atomic(path, os.str());
}

nlohmann::json open_checkpoint(const std::filesystem::path& path, torch::serialize::InputArchive& ar) {
  const std::string what = path.string();
  NE_CHECK(std::filesystem::exists(path), CheckpointError, "{}: no such checkpoint", what);
  try {
    ar.load_from(path.string());
  } catch (const c10::Error& e) {
    throw CheckpointError(fmt::format("{}: not a noiseerasar checkpoint ({})", what, e.what_without_backtrace()));
  }
  c10::IValue metav;
  NE_CHECK(ar.try_read("__noiseerasar_meta__", metav) && metav.isString(), CheckpointError,
           "{}: no noiseerasar metadata (a plain PyTorch state dict? use `noiseerasar import-weights`)", what);
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(metav.toStringRef());
  } catch (const nlohmann::json::exception& e) {
    throw CheckpointError(fmt::format("{}: bad metadata JSON: {}", what, e.what()));
  }
  const int version = meta.value("format_version", -1);
  NE_CHECK(version == kCheckpointFormatVersion, CheckpointError, "{}: checkpoint format_version {} (this build reads {})",
           what, version, kCheckpointFormatVersion);
  return meta;
}

ModelSpec spec_of_checkpoint(const nlohmann::json& meta, const std::string& what) {
  try {
    return ModelSpec::from_json(meta.at("spec"));
  } catch (const std::exception& e) {
    throw CheckpointError(fmt::format("{}: bad model spec: {}", what, e.what()));
  }
}

std::pair<ModelSpec, Classifier> load_classifier(const std::filesystem::path& path, torch::Device device) {
  const std::string what = path.string();
  torch::serialize::InputArchive ar;
  const auto meta = open_checkpoint(path, ar);
  NE_CHECK(meta.value("kind", std::string("noiseerasar-classifier")) == "noiseerasar-classifier", CheckpointError,
           "{}: a {} checkpoint, not a classifier (an encoder of `pretrain` has no head: use it with --init-from or "
           "eval --knn)", what, meta.value("kind", std::string()));
  const ModelSpec spec = spec_of_checkpoint(meta, what);
  auto model = make_classifier(spec);
  StateDict entries;
  for (auto& [k, v] : module_state_dict(*model)) {
    torch::Tensor t;
    NE_CHECK(ar.try_read(k, t), CheckpointError, "{}: missing key '{}' (expected shape {})", what, k, c10::str(v.sizes()));
    entries.emplace_back(k, t);
  }
  load_classifier_state(*model, entries, what);
  model->to(device);
  return {spec, model};
}

}  // namespace ne::models
