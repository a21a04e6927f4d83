#pragma once
// One torch-free vocabulary for the names `train`, `grid` and `report` share: which pipeline
// method a summary row belongs to, and how a noise setting is written in names and in tables.
#include <string>
#include <vector>

namespace ne::vocab {

// The pipeline method (a `methods` entry: ce, sop, npc, noiseerasar) a summary row or grid method
// belongs to: ce, sop, npc themselves; "ce+pretrain" / "sop+pretrain" their base method (the same
// entry trains them, warm-started); coteach, coteach-<modality>, ensemble, ensemble-val and
// noiseerasar -> noiseerasar. Empty for a name outside the vocabulary.
std::string method_group(const std::string& row);
// "clean", "symmetric20", "asymmetric40": the noise part of a cell or run name
std::string noise_tag(const std::string& type, double ratio);
// "clean", "symmetric 20%": the noise setting in a table
std::string noise_label(const std::string& type, double ratio);
// "joint", "bone", "motion": the pipeline's streams in their order, as run folders name them
// (data::kStreams' names, for the torch-free readers of those folders; a test keeps them equal)
const std::vector<std::string>& stream_names();

}  // namespace ne::vocab
