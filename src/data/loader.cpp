#include <torch/torch.h>

#include "data/loader.h"

#include "common/error.h"
#include "common/log.h"
#include "data/ucla_feeder.h"

namespace ne::data {

Loader::Loader(const Split& split, const SkeletonLayout& layout, LoaderOptions opts, std::vector<std::int64_t> labels)
    : split_(split), layout_(layout), opts_(std::move(opts)), labels_(std::move(labels)) {
  NE_CHECK(opts_.batch_size >= 1, ConfigError, "batch size must be >= 1");
  NE_CHECK(opts_.window >= 2, ConfigError, "window must be >= 2 frames");
  NE_CHECK(opts_.p_min > 0 && opts_.p_min <= opts_.p_max && opts_.p_max <= 1.0, ConfigError,
           "crop interval must satisfy 0 < p_min <= p_max <= 1");
  NE_CHECK(!opts_.modalities.empty(), ConfigError, "loader needs at least one modality");
  NE_CHECK(opts_.shard_count >= 1 && opts_.shard_rank >= 0 && opts_.shard_rank < opts_.shard_count, ConfigError,
           "loader shard {} of {}", opts_.shard_rank, opts_.shard_count);
  const auto C = split.array().shape()[1];
  // The NW-UCLA feeder rotates about x and y in 3-D and normalises x, y, z: no 2-D version.
  const auto R = opts_.coords > 0 ? std::min<std::int64_t>(opts_.coords, C) : C;  // channels the rotation turns
  NE_CHECK(opts_.feeder != Feeder::ucla || (C == 3 && R == 3), ConfigError,
           "data.feeder \"ucla\" (the CTR-GCN NW-UCLA feeder: 3-D view rotation, x/y/z normalisation) needs 3 "
           "coordinate channels; split {} has {} channels, {} of them coordinates: use data.feeder \"ntu\"{}",
           split.name(), C, R, R == 2 ? " (its data.random_rot rotates 2-D skeletons in the x-y plane)" : "");
  if (opts_.augment && opts_.random_rot && opts_.feeder == Feeder::ntu && R != 2 && R != 3)
    NE_LOG_WARN("data.random_rot is skipped: split {} has {} coordinate channels (it rotates 2 or 3)",
                split.name(), R);
  rot_channels_ = (R == 2 || R == 3) ? R : 0;
  if (labels_.empty()) labels_ = split_.labels();
  NE_CHECK(static_cast<std::int64_t>(labels_.size()) == split_.size(), DataError, "{} labels for {} samples in split {}",
           labels_.size(), split_.size(), split_.name());
  if (opts_.subset.empty()) {
    order_base_.resize(split_.size());
    for (std::int64_t i = 0; i < split_.size(); ++i) order_base_[i] = i;
  } else {
    order_base_ = opts_.subset;
    for (auto i : order_base_)
      NE_CHECK(i >= 0 && i < split_.size(), DataError, "subset index {} outside split {} (N = {})", i, split_.name(),
               split_.size());
  }
}

Loader::~Loader() { stop(); }

std::int64_t Loader::batches_per_epoch() const {
  const std::int64_t W = opts_.shard_count, n = (size() + W - 1) / W, b = opts_.batch_size;
  return opts_.drop_last ? n / b : (n + b - 1) / b;
}

std::vector<std::uint64_t> Loader::sample_seeds(int epoch, const std::vector<std::int64_t>& slots) const {
  // one stream per (seed, epoch, slot of the epoch's order): a sample's draws do not depend on
  // which batch or process it lands in
  const auto epoch_seed = derive_seed(opts_.seed, 0xA116000000000000ULL + static_cast<std::uint64_t>(epoch));
  std::vector<std::uint64_t> seeds;
  seeds.reserve(slots.size());
  for (auto s : slots) seeds.push_back(derive_seed(epoch_seed, static_cast<std::uint64_t>(s)));
  return seeds;
}

Batch Loader::make_batch(const std::vector<std::int64_t>& idx, Rng& rng, std::int64_t batch_index) const {
  std::vector<std::uint64_t> seeds;
  for (std::size_t i = 0; i < idx.size(); ++i) seeds.push_back(rng.next_u64());
  return make_batch(idx, seeds, batch_index);
}

Batch Loader::make_batch(const std::vector<std::int64_t>& idx, const std::vector<std::uint64_t>& seeds,
                         std::int64_t batch_index) const {
  const auto B = static_cast<std::int64_t>(idx.size());
  NE_CHECK(seeds.size() == idx.size(), Error, "make_batch: {} seeds for {} samples", seeds.size(), idx.size());
  const auto& shape = split_.array().shape();  // (N, C, T, V, M)
  auto x = torch::empty({B, shape[1], shape[2], shape[3], shape[4]}, torch::kFloat);
  std::vector<std::int32_t> valid(B);
  std::vector<std::int64_t> y(B), yt(B);
  std::vector<Rng> rngs;
  rngs.reserve(B);
  for (std::int64_t b = 0; b < B; ++b) {
    split_.copy_sample(idx[b], x[b].data_ptr<float>());
    split_.release(idx[b]);
    valid[b] = split_.frames()[idx[b]];
    y[b] = labels_[idx[b]];
    yt[b] = split_.labels()[idx[b]];
    rngs.emplace_back(seeds[b]);
  }
  // every draw of sample b comes from rngs[b]
  auto per_sample = [&](const torch::Tensor& batch, auto&& f) {
    std::vector<torch::Tensor> rows;
    for (std::int64_t b = 0; b < B; ++b) rows.push_back(f(batch.narrow(0, b, 1), rngs[b]));
    return torch::cat(rows);
  };
  auto view = [&](bool strong) {
    torch::Tensor joints;
    const bool train = opts_.augment || strong;
    if (opts_.feeder == Feeder::ucla) {
      joints = torch::empty({B, shape[1], opts_.window, shape[3], shape[4]}, torch::kFloat);
      for (std::int64_t b = 0; b < B; ++b)
        ucla_transform(x[b].data_ptr<float>(), static_cast<int>(shape[2]), static_cast<int>(shape[3]),
                       static_cast<int>(shape[4]), valid[b], train, opts_.window, rngs[b], joints[b].data_ptr<float>());
    } else {
      CropPlan plan;
      for (std::int64_t b = 0; b < B; ++b) {
        auto one = plan_crop({valid[b]}, train, opts_.p_min, opts_.p_max, opts_.test_p, opts_.min_crop, rngs[b]);
        plan.start.push_back(one.start[0]);
        plan.length.push_back(one.length[0]);
      }
      joints = crop_resize(x, plan, opts_.window);
      if (train && opts_.random_rot && rot_channels_ > 0) {
        const double theta = (strong ? 2.0 : 1.0) * opts_.rot_theta;
        const auto rotate = [&](const torch::Tensor& j, Rng& r) { return random_rotate(j, theta, r); };
        if (rot_channels_ == joints.size(1)) {
          joints = per_sample(joints, rotate);
        } else {  // x, y turned; the score (or other per-joint extras) kept
          auto head = per_sample(joints.slice(1, 0, rot_channels_).contiguous(), rotate);
          joints = torch::cat({head, joints.slice(1, rot_channels_)}, 1);
        }
      }
    }
    if (strong && opts_.strong_joint_drop > 0)
      joints = per_sample(joints, [&](const torch::Tensor& j, Rng& r) { return drop_joints(j, opts_.strong_joint_drop, r); });
    return joints;
  };
  const auto joints = view(false);
  // drawn after the first view, so the first view is the same with or without a second one
  const auto joints2 = opts_.second_view ? view(true) : torch::Tensor();
  Batch batch;
  for (auto m : opts_.modalities) batch.x.push_back(make_modality(joints, m, layout_).contiguous());
  if (joints2.defined())
    for (auto m : opts_.modalities) batch.x2.push_back(make_modality(joints2, m, layout_).contiguous());
  batch.y = torch::tensor(y, torch::kLong);
  batch.y_true = torch::tensor(yt, torch::kLong);
  batch.index = torch::tensor(idx, torch::kLong);
  batch.batch_index = batch_index;
  return batch;
}

std::vector<std::int64_t> Loader::epoch_slots() const {
  // DistributedSampler: the order padded (with its first slots) to a multiple of the shard
  // count, then every shard_count-th slot from shard_rank
  const std::int64_t n = size(), W = opts_.shard_count;
  const std::int64_t per = (n + W - 1) / W;
  std::vector<std::int64_t> slots;
  if (n == 0) return slots;
  slots.reserve(per);
  for (std::int64_t j = 0; j < per; ++j) slots.push_back((j * W + opts_.shard_rank) % n);
  return slots;
}

void Loader::produce(int epoch, std::int64_t first_batch) {
  try {
    auto order = order_base_;
    if (opts_.shuffle) {
      Rng order_rng(derive_seed(opts_.seed, 0x5EED0000ULL + static_cast<std::uint64_t>(epoch)));
      order_rng.shuffle(order);
    }
    const auto slots = epoch_slots();
    const std::int64_t nb = batches_per_epoch(), bs = opts_.batch_size, n = static_cast<std::int64_t>(slots.size());
    for (std::int64_t b = first_batch; b < nb; ++b) {
      if (b % batch_stride_ != batch_offset_) continue;
      std::vector<std::int64_t> sl(slots.begin() + b * bs, slots.begin() + std::min<std::int64_t>(n, (b + 1) * bs));
      std::vector<std::int64_t> idx;
      idx.reserve(sl.size());
      for (auto s : sl) idx.push_back(order[s]);
      Batch batch = make_batch(idx, sample_seeds(epoch, sl), b);
      std::unique_lock<std::mutex> lk(mu_);
      cv_.wait(lk, [&] { return stop_ || static_cast<int>(queue_.size()) < std::max(1, opts_.prefetch); });
      if (stop_) return;
      queue_.push_back(std::move(batch));
      cv_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lk(mu_);
    error_ = std::current_exception();
  }
  std::lock_guard<std::mutex> lk(mu_);
  done_ = true;
  cv_.notify_all();
}

void Loader::set_batch_shard(int offset, int stride) {
  NE_CHECK(stride >= 1 && offset >= 0 && offset < stride, Error, "batch shard {} of {}", offset, stride);
  stop();
  batch_offset_ = offset;
  batch_stride_ = stride;
}

void Loader::stop() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
    cv_.notify_all();
  }
  if (worker_.joinable()) worker_.join();
  queue_.clear();
  stop_ = false;
  done_ = true;
}

void Loader::start_epoch(int epoch, std::int64_t first_batch) {
  stop();
  error_ = nullptr;
  done_ = false;
  worker_ = std::thread([this, epoch, first_batch] { produce(epoch, first_batch); });
}

std::optional<Batch> Loader::next() {
  std::unique_lock<std::mutex> lk(mu_);
  cv_.wait(lk, [&] { return !queue_.empty() || done_; });
  if (!queue_.empty()) {
    Batch b = std::move(queue_.front());
    queue_.pop_front();
    cv_.notify_all();
    return b;
  }
  if (error_) std::rethrow_exception(error_);
  return std::nullopt;
}

}  // namespace ne::data
