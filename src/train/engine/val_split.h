#pragma once
// The validation hold-out: a seeded, stratified (by the training labels, i.e. the noisy ones a
// user actually has) fraction of the training split. Disjoint from the rest; the same for every
// stage that uses the same labels and seed.
#include <cstdint>
#include <vector>

namespace ne::train {

struct ValSplit {
  std::vector<std::int64_t> train, val;  // split positions, each ascending
};

ValSplit make_val_split(const std::vector<std::int64_t>& labels, int num_classes, double fraction, std::uint64_t seed);

}  // namespace ne::train
