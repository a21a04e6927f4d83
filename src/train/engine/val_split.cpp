#include "train/engine/val_split.h"

#include <algorithm>
#include <cmath>

#include "common/rng.h"
#include "common/seed_streams.h"

namespace ne::train {

ValSplit make_val_split(const std::vector<std::int64_t>& labels, int K, double fraction, std::uint64_t seed) {
  std::vector<std::vector<std::int64_t>> by_class(K);
  for (std::size_t i = 0; i < labels.size(); ++i) by_class[labels[i]].push_back(static_cast<std::int64_t>(i));
  Rng rng(derive_seed(seed, seed_stream::kValSplit));
  ValSplit s;
  for (auto& members : by_class) {
    rng.shuffle(members);
    const auto n_val = static_cast<std::size_t>(std::round(fraction * members.size()));
    s.val.insert(s.val.end(), members.begin(), members.begin() + n_val);
    s.train.insert(s.train.end(), members.begin() + n_val, members.end());
  }
  std::sort(s.train.begin(), s.train.end());
  std::sort(s.val.begin(), s.val.end());
  return s;
}

}  // namespace ne::train
