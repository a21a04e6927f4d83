#pragma once
// Per-sequence descriptors for instance-dependent label noise: for every (channel, joint, person)
// the mean and the standard deviation over the valid frames. D = 2*C*V*M. Streams the split.
#include <vector>

#include "data/dataset.h"

namespace ne::data {

std::vector<float> sequence_descriptors(const Split& split, const DatasetMeta& meta, int* dim);

}  // namespace ne::data
