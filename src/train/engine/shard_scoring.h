#pragma once
// Scoring every sample of a loader, in a multi-process job too: each process scores its share of
// the batches (Loader::set_batch_shard) and every process ends with every row, in the loader's
// order; one process simply scores every batch.
#include <torch/torch.h>

#include <cstdint>
#include <functional>

#include "data/loader.h"
#include "train/engine/parallel.h"

namespace ne::train {

// score(batch) gives (n, columns) rows for the batch's n samples, any dtype; the result is (N,
// columns) float64 over one pass of `loader` (no grad), equal on every process of `par`.
torch::Tensor score_all(Parallel& par, data::Loader& loader, const std::function<torch::Tensor(const data::Batch&)>& score,
                        std::int64_t columns);

}  // namespace ne::train
