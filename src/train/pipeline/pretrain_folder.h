#pragma once
// The shared folder name of a pretraining (the pipeline's pretrain-<modality> nodes).
#include <string>

#include "train/config.h"

namespace ne::train {

// "<dataset folder name>-<modality>-<8 hex digits>": the hash of c's identity without its name,
// out, threads, parallel_nets, nan_policy and the keys TrainConfig gained since (while at their
// defaults); stable across versions (tests/data/train/pretrain_joint_config.json is a stored one).
std::string pretrain_folder_name(const TrainConfig& c);

}  // namespace ne::train
