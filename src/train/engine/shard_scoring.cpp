#include <torch/torch.h>

#include "train/engine/shard_scoring.h"

#include "common/error.h"

namespace ne::train {

torch::Tensor score_all(Parallel& par, data::Loader& loader, const std::function<torch::Tensor(const data::Batch&)>& score,
                        std::int64_t columns) {
  const bool sharded = par.multi();
  if (sharded) loader.set_batch_shard(par.rank(), par.world_size());
  std::vector<torch::Tensor> rows;
  try {
    torch::NoGradGuard ng;
    loader.start_epoch(0);
    while (auto b = loader.next()) {
      auto r = score(*b).to(torch::kCPU).to(torch::kDouble);
      NE_CHECK(r.dim() == 2 && r.size(0) == b->index.size(0) && r.size(1) == columns, Error,
               "scoring: a batch of {} samples gave rows of shape {} (want {} columns)", b->index.size(0),
               c10::str(r.sizes()), columns);
      // the batch's position in the loader's order, to restore that order after gathering
      rows.push_back(torch::cat({r, torch::full({r.size(0), 1}, static_cast<double>(b->batch_index), torch::kDouble)}, 1));
    }
  } catch (...) {
    if (sharded) loader.set_batch_shard(0, 1);
    throw;
  }
  auto mine = rows.empty() ? torch::empty({0, columns + 1}, torch::kDouble) : torch::cat(rows);
  if (!sharded) return mine.narrow(1, 0, columns).contiguous();
  loader.set_batch_shard(0, 1);
  // each batch lies wholly in one process and keeps its rows' order: a stable sort by batch
  auto all = torch::cat(par.all_gather_rows(mine));
  auto order = std::get<1>(all.select(1, columns).sort(/*stable=*/true, 0, false));
  return all.index_select(0, order).narrow(1, 0, columns).contiguous();
}

}  // namespace ne::train
