#pragma once
// How the processes of a run work together, as the Trainer sees it: one strategy with two
// implementations. SingleProcess: every reduction is the identity and nothing waits. C10dGroup:
// the processes of a multi-process job (dist/world.h, joined by dist::init) sum an epoch's
// counts, start from rank 0's networks, agree on an interrupt and wait for rank 0's files. Only
// rank 0 writes a run's outputs (writes()).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

namespace ne::train {

class Method;     // the strategy of the loop (method.h)
struct EpochSums; // engine/train_state.h

class Parallel {
 public:
  virtual ~Parallel() = default;
  virtual int rank() const = 0;
  virtual int world_size() const = 0;
  bool multi() const { return world_size() > 1; }
  bool writes() const { return rank() == 0; }  // the one process that writes the run's outputs
  virtual double lr_scale() const = 0;         // --scale-lr: the number of processes, else 1
  virtual bool sync_bn() const = 0;            // BatchNorm statistics over the global batch
  virtual std::string describe() const = 0;    // "rank 1/2 (gloo, torchrun)"; one process: ""
  // Every process takes rank 0's networks (parameters and buffers).
  virtual void share_networks(Method& m) = 0;
  // True on every process when `flag` is true on any.
  virtual bool any(bool flag) = 0;
  // Every process waits here for the others (rank 0's files exist after it).
  virtual void barrier() = 0;
  // In place: a partial epoch's sums and the method's epoch statistics summed over every process.
  virtual void reduce(EpochSums& sums, Method& m) = 0;
  // After reduce(): rank 0 holds the sums so far, the others count afresh (their seconds stay).
  virtual void keep_on_writer(EpochSums& sums, Method& m) = 0;
  // The end of an epoch: reduce(), steps and skipped batches per process, and (without
  // synchronised BatchNorm) rank 0's BatchNorm statistics for every process, as DDP.
  virtual void end_epoch(EpochSums& sums, Method& m) = 0;
  // The seed of a step on this process: rank 0 (and a single process) keeps the plain stream.
  virtual std::uint64_t step_seed(std::uint64_t seed) const = 0;
  // Back-propagates `loss` (this process's local-batch mean) with the gradients of `params`
  // averaged over the processes while backward runs, as DDP (one process: loss.backward()).
  virtual void backward_and_average(const at::Tensor& loss, const std::vector<at::Tensor>& params) = 0;
  // In place: t summed over every process (a method's epoch statistics).
  virtual void allreduce_sum(at::Tensor& t) = 0;
  // Scoring a loader's samples (shard_scoring.h): this process's share of its batches (rank,
  // world_size) and every process's rows, in rank order.
  virtual std::vector<at::Tensor> all_gather_rows(const at::Tensor& mine) = 0;
};

class SingleProcess : public Parallel {
 public:
  int rank() const override { return 0; }
  int world_size() const override { return 1; }
  double lr_scale() const override { return 1.0; }
  bool sync_bn() const override { return false; }
  std::string describe() const override { return ""; }
  void share_networks(Method&) override {}
  bool any(bool flag) override { return flag; }
  void barrier() override {}
  void reduce(EpochSums&, Method&) override {}
  void keep_on_writer(EpochSums&, Method&) override {}
  void end_epoch(EpochSums&, Method&) override {}
  std::uint64_t step_seed(std::uint64_t seed) const override { return seed; }
  void backward_and_average(const at::Tensor& loss, const std::vector<at::Tensor>& params) override;
  void allreduce_sum(at::Tensor&) override {}
  std::vector<at::Tensor> all_gather_rows(const at::Tensor& mine) override { return {mine}; }
};

// The job this process joined with dist::init (ne::Error when it joined none).
std::shared_ptr<Parallel> c10d_group();
// This process's: c10d_group() inside a multi-process job, else a SingleProcess.
std::shared_ptr<Parallel> process_parallel();

}  // namespace ne::train
