#pragma once
// Training flags shared by `train`, `moe` and `run`: precedence defaults < --config file <
// --set key=value < explicit flags.
#include <cxxopts.hpp>
#include <nlohmann/json.hpp>

#include "train/config.h"

namespace ne::cli {

void add_train_flags(cxxopts::Options& opts);
// Builds the config from the parsed flags (reads --config, applies --set and flags).
train::TrainConfig train_config_from_flags(const cxxopts::ParseResult& r, train::TrainConfig base = {});
// Applies "a.b=value" (value parsed as JSON, else as a string) to a config.
void apply_set(train::TrainConfig& cfg, const std::string& kv);
// --dump-config: prints `resolved` (the config the command would run with) and returns true, so
// the caller exits before doing any work; false when the flag is absent.
bool dump_config_if_asked(const cxxopts::ParseResult& r, const nlohmann::json& resolved);
// The dataset default: the built-in synthetic dataset at data/synth, generated when missing.
std::string default_dataset();

}  // namespace ne::cli
