#pragma once
// The process group of a multi-process data-parallel job, on PyTorch's c10d (TCPStore rendezvous,
// ProcessGroupGloo on CPU, ProcessGroupNCCL on CUDA). One process per device; every function is a
// collective that each rank calls in the same order, except the queries. Without init() (or with a
// world of one process) the collectives are no-ops and the queries describe a single process.
// A peer that exits or stops answering makes the collective throw ne::Error naming the operation
// and the timeout, so no rank waits forever.
#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "dist/launch_env.h"

namespace ne::dist {

struct Options {
  std::string backend = "auto";  // auto (gloo on CPU, nccl on CUDA) | gloo | nccl
  int timeout_s = 300;           // rendezvous and every collective
  bool sync_bn = false;          // BatchNorm statistics over the global batch (models/sync_norm.h)
  bool scale_lr = false;         // the learning rate times the number of processes (linear scaling)
  double bucket_cap_mb = 25;     // gradient all-reduce buckets (backward_and_average)
};

// Joins the job (rendezvous at env.master_addr:master_port); a no-op for a world of one.
void init(const LaunchEnv& env, const Options& o, bool cuda);
void shutdown();

bool active();  // a world of more than one process
int rank();
int world_size();
int local_rank();
bool is_writer();  // rank 0: the only process that writes run outputs
const std::string& backend_name();
bool sync_bn();
double lr_scale();  // world_size() with Options::scale_lr, else 1
std::string describe();  // "rank 1/2 (gloo, torchrun)"

// In place: every rank ends with the elementwise sum over ranks.
void allreduce_sum(std::vector<torch::Tensor>& tensors);
void allreduce_sum(torch::Tensor& t);
// True on every rank when `flag` is true on any rank.
bool any(bool flag);
// loss.backward(), then every gradient of `params` replaced by its mean over the processes,
// reduced in flattened buckets (not one call per tensor) whose all-reduce starts as soon as
// backward has produced their gradients (dist/grad_reducer.h; overlap false: after backward, for
// comparison). A gradient undefined on every process stays undefined; one undefined on some
// processes counts as zeros there. bucket_bytes <= 0: Options::bucket_cap_mb. Without a job:
// loss.backward().
void backward_and_average(const torch::Tensor& loss, const std::vector<torch::Tensor>& params,
                          std::int64_t bucket_bytes = 0, bool overlap = true);
// buckets of the last backward_and_average that started before backward had ended, and all of them
std::pair<int, int> last_overlap();
// In place: every rank ends with root's values (flattened per dtype and device).
void broadcast(const std::vector<torch::Tensor>& tensors, int root = 0);
// Each rank's `rows` (same trailing shape and dtype on every rank, any number of rows), in rank order.
std::vector<torch::Tensor> all_gather_rows(const torch::Tensor& rows);
void barrier();

}  // namespace ne::dist
