#pragma once
// Where `noiseerasar stream` and `bench --stream` get a predictor from: a classifier checkpoint
// with the training config beside it (a run directory's config.json: modality, data.feeder,
// data.window, data.test_p, dataset), or a finished CM-MoE run directory (expert.pt, the
// experts' copies expert_{joint,bone,motion}.pt, moe_config.json's training config), or random
// weights of a spec (benchmarks).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "stream/predictor.h"

namespace ne::stream {

// Given on the command line, they win over the run's config (needed for a checkpoint without one).
struct SourceOverrides {
  std::optional<data::Feeder> feeder;
  std::optional<int> frames;
  std::optional<data::Modality> modality;
  std::string dataset;  // for the class names (default: the config's dataset, when it exists)
};

struct LoadedPredictor {
  StreamPredictor predictor;
  std::vector<std::string> class_names;  // empty when no dataset was found
  std::filesystem::path config;          // the config read ("" when none)
};

LoadedPredictor load_checkpoint_predictor(const std::filesystem::path& ckpt, const SourceOverrides& o);
// run: a CM-MoE run directory, or its expert.pt
LoadedPredictor load_moe_predictor(const std::filesystem::path& run, const SourceOverrides& o);

// Random weights (seeded): a classifier of `spec`, or a CM-MoE of three such experts and a gate of
// `gate_width`, with the view `view`.
StreamPredictor random_predictor(const models::ModelSpec& spec, bool moe, int gate_width, const ViewOptions& view);

}  // namespace ne::stream
