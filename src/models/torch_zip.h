#pragma once
// PyTorch's torch.save zip format for a state dict (an OrderedDict of name -> tensor), read and
// written without Python: <prefix>/data.pkl (pickle protocol 2, tensors as
// torch._utils._rebuild_tensor_v2 over persistent-id storages), <prefix>/data/<key> (raw
// little-endian storage bytes), <prefix>/version. Only what state dicts use is supported.
#include <torch/torch.h>

#include <filesystem>
#include <string>

#include "models/state_dict.h"

namespace ne::models {

// Reads a torch.save()d state dict (also a dict holding one under "state_dict", "model" or
// "state_dict_ema"). Throws CheckpointError naming the file on anything unexpected.
StateDict read_torch_state_dict(const std::filesystem::path& path);
// Writes `sd` so that Python's torch.load returns an OrderedDict that load_state_dict accepts.
void write_torch_state_dict(const std::filesystem::path& path, const StateDict& sd);

}  // namespace ne::models
