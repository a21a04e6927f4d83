#pragma once
// Batches from a memory-mapped split, built on a background thread with a bounded prefetch
// queue. Each epoch's order depends only on (seed, epoch) and each sample's augmentation draws
// only on (seed, epoch, its slot in that order), so an epoch can be resumed at any batch with
// identical data, and sharding an epoch over processes (shard_rank / shard_count, as PyTorch's
// DistributedSampler) does not change what a sample sees.
#include <torch/torch.h>

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "data/augment.h"
#include "data/dataset.h"
#include "data/features.h"

namespace ne::data {

struct LoaderOptions {
  int batch_size = 64;
  bool shuffle = true;
  bool drop_last = true;
  bool augment = true;           // random crop in [p_min, p_max] + random rotation; else centre crop
  int window = 64;               // frames after crop + resize
  double p_min = 0.5, p_max = 1.0;
  double test_p = 0.95;
  int min_crop = 64;             // the reference's hard-coded minimum crop length
  bool random_rot = true;
  int coords = 0;                // coordinate channels the rotation turns (DatasetMeta::coord_channels); 0: all of C = 2 or 3
  double rot_theta = 0.3;
  std::vector<Modality> modalities = {Modality::joint};  // one tensor per modality, same draws
  std::uint64_t seed = 1;
  int prefetch = 2;              // batches built ahead
  std::vector<std::int64_t> subset;  // dataset indices to use (empty = all; may repeat)
  // This process's share of each epoch (DistributedSampler): the epoch's order padded with its
  // first slots to a multiple of shard_count, then slots shard_rank, shard_rank + shard_count, ...
  int shard_rank = 0, shard_count = 1;
  Feeder feeder = Feeder::ntu;   // data/kinds.h
  // A second, strongly augmented view of every sample in Batch::x2 (SOP+'s consistency term).
  // There is no reference strong augmentation for skeletons; ours: an independent draw of the
  // training augmentation with twice the rotation range (ntu feeder; the ucla feeder's own
  // draw is already +-60 degrees and a 0.5-1.5 scale), then every joint of a sample zeroed
  // over the whole window with probability `strong_joint_drop` (a skeleton Cutout).
  bool second_view = false;
  double strong_joint_drop = 0.1;
};

struct Batch {
  std::vector<torch::Tensor> x;  // per modality (B, C, window, V, M) float
  std::vector<torch::Tensor> x2; // the strong second view, per modality (only with second_view)
  torch::Tensor y;               // (B,) long: the labels used for training (noisy if given)
  torch::Tensor y_true;          // (B,) long: the dataset's true labels
  torch::Tensor index;           // (B,) long: dataset indices (positions in the split)
  std::int64_t batch_index = 0;
};

class Loader {
 public:
  // labels: training labels per split position (e.g. noisy); empty = the split's true labels.
  Loader(const Split& split, const SkeletonLayout& layout, LoaderOptions opts, std::vector<std::int64_t> labels = {});
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  std::int64_t size() const { return static_cast<std::int64_t>(order_base_.size()); }  // samples per epoch, all shards
  std::int64_t batches_per_epoch() const;  // this shard's
  // Builds only the batches b with b % stride == offset (sharded evaluation; the default 0 of 1:
  // all). Takes effect at the next start_epoch.
  void set_batch_shard(int offset, int stride);
  // Starts producing epoch `epoch` from batch `first_batch` (for exact mid-epoch resume).
  void start_epoch(int epoch, std::int64_t first_batch = 0);
  std::optional<Batch> next();  // nullopt at the end of the epoch; rethrows loader errors
  const LoaderOptions& options() const { return opts_; }
  // Builds one batch synchronously from explicit indices and one seed per sample (every draw of
  // sample i comes from a generator seeded with seeds[i]), or seeds drawn from rng (tests).
  Batch make_batch(const std::vector<std::int64_t>& indices, const std::vector<std::uint64_t>& seeds,
                   std::int64_t batch_index) const;
  Batch make_batch(const std::vector<std::int64_t>& indices, Rng& rng, std::int64_t batch_index) const;

 private:
  void stop();
  void produce(int epoch, std::int64_t first_batch);
  std::vector<std::int64_t> epoch_slots() const;  // this shard's slots of the epoch's order
  std::vector<std::uint64_t> sample_seeds(int epoch, const std::vector<std::int64_t>& slots) const;

  const Split& split_;
  SkeletonLayout layout_;
  LoaderOptions opts_;
  std::int64_t rot_channels_ = 0;  // leading channels the rotation augmentation turns (0: none)
  std::vector<std::int64_t> labels_;
  std::vector<std::int64_t> order_base_;
  int batch_offset_ = 0, batch_stride_ = 1;
  std::thread worker_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Batch> queue_;
  bool done_ = true, stop_ = false;
  std::exception_ptr error_;
};

}  // namespace ne::data
