#include "data/dataset.h"

#include <cmath>
#include <cstring>
#include <fstream>

#include <fmt/ranges.h>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "data/frames.h"

namespace ne::data {

Split::Split(const std::filesystem::path& dir, const DatasetMeta& meta, const std::string& name) : name_(name) {
  const auto& sm = meta.split(name);
  auto dpath = split_data_path(dir, name);
  data_ = std::make_unique<npy::MappedArray>(dpath);
  data_->expect_dtype(npy::DType::f32);
  const std::vector<std::int64_t> want = {sm.count, meta.channels, meta.max_frames, meta.joints(), meta.persons};
  NE_CHECK(data_->shape() == want, DataError, "{}: shape {} but meta.json implies (N={}, C={}, T={}, V={}, M={})",
           dpath.string(), data_->header().shape_str(), sm.count, meta.channels, meta.max_frames, meta.joints(),
           meta.persons);
  sample_floats_ = static_cast<std::int64_t>(data_->row_bytes() / sizeof(float));
  auto lpath = split_label_path(dir, name);
  std::vector<std::int64_t> lshape;
  labels_ = npy::load<std::int64_t>(lpath, &lshape);
  NE_CHECK(lshape.size() == 1 && lshape[0] == sm.count, DataError, "{}: {} labels for {} samples", lpath.string(),
           labels_.size(), sm.count);
  for (std::size_t i = 0; i < labels_.size(); ++i)
    NE_CHECK(labels_[i] >= 0 && labels_[i] < meta.num_classes, DataError, "{}: label {} of sample {} not in 0..{}",
             lpath.string(), labels_[i], i, meta.num_classes - 1);
  auto fpath = split_frames_path(dir, name);
  if (std::filesystem::exists(fpath)) {
    std::vector<std::int64_t> fshape;
    frames_ = npy::load<std::int32_t>(fpath, &fshape);
    NE_CHECK(fshape.size() == 1 && fshape[0] == sm.count, DataError, "{}: {} frame counts for {} samples",
             fpath.string(), frames_.size(), sm.count);
    for (auto f : frames_)
      NE_CHECK(f >= 0 && f <= meta.max_frames, DataError, "{}: frame count {} not in 0..{}", fpath.string(), f,
               meta.max_frames);
  } else {
    frames_.resize(labels_.size());
    for (std::int64_t i = 0; i < size(); ++i) {
      frames_[i] = count_valid_frames(sample(i), meta.channels, meta.max_frames, meta.joints(), meta.persons);
      data_->release_rows(i, i + 1);
    }
  }
  auto npath = split_names_path(dir, name);
  if (std::filesystem::exists(npath)) {
    std::ifstream in(npath);
    std::string line;
    while (std::getline(in, line)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (!line.empty()) names_.push_back(line);
    }
    NE_CHECK(static_cast<std::int64_t>(names_.size()) == sm.count, DataError, "{}: {} names for {} samples",
             npath.string(), names_.size(), sm.count);
  }
}

void Split::copy_sample(std::int64_t i, float* dst) const {
  NE_CHECK(i >= 0 && i < size(), DataError, "{}: sample index {} out of range (N = {})", data_->path().string(), i,
           size());
  const float* src = sample(i);
  std::memcpy(dst, src, static_cast<std::size_t>(sample_floats_) * sizeof(float));
  for (std::int64_t k = 0; k < sample_floats_; ++k)
    if (!std::isfinite(dst[k]))
      throw DataError(fmt::format("{}: sample {} holds a non-finite value (NaN or Inf) at flat offset {}",
                                  data_->path().string(), i, k));
}

Dataset::Dataset(std::filesystem::path dir) : dir_(std::move(dir)), meta_(DatasetMeta::load(dir_)) {}

const Split& Dataset::split(const std::string& name) const {
  auto it = splits_.find(name);
  if (it == splits_.end()) it = splits_.emplace(name, std::make_unique<Split>(dir_, meta_, name)).first;
  return *it->second;
}

std::vector<std::int64_t> Dataset::noisy_labels(const std::string& label_name, const std::string& split_name) const {
  auto p = noisy_label_path(dir_, label_name);
  NE_CHECK(std::filesystem::exists(p), DataError, "no label file {} (make it with `noiseerasar noise --name {}`)",
           p.string(), label_name);
  std::vector<std::int64_t> shape;
  auto y = npy::load<std::int64_t>(p, &shape);
  const auto& sp = split(split_name);
  NE_CHECK(shape.size() == 1 && shape[0] == sp.size(), DataError,
           "{}: shape ({}) holds {} labels but split '{}' has {} samples (need shape ({},))", p.string(),
           fmt::join(shape, ", "), y.size(), split_name, sp.size(), sp.size());
  for (std::size_t i = 0; i < y.size(); ++i)
    NE_CHECK(y[i] >= 0 && y[i] < meta_.num_classes, DataError, "{}: label {} at {} not in 0..{}", p.string(), y[i], i,
             meta_.num_classes - 1);
  auto report = p.parent_path() / (label_name + ".json");
  if (std::filesystem::exists(report)) {
    auto j = json::read_file(report);
    if (j.contains("true_labels_fingerprint")) {
      const auto want = json::get<std::string>(j, "true_labels_fingerprint", report.string()),
                 have = labels_fingerprint(sp.labels());
      NE_CHECK(want == have, DataError,
               "{}: made from other true labels than split '{}' now has (fingerprint {} vs {}): the dataset was "
               "rewritten after the noise was injected; run `noiseerasar noise --name {}` again",
               p.string(), split_name, want, have, label_name);
    }
  }
  return y;
}

std::string labels_fingerprint(const std::vector<std::int64_t>& labels) {
  std::uint64_t h = 1469598103934665603ULL;
  for (std::int64_t y : labels)
    for (int b = 0; b < 8; ++b) {
      h ^= static_cast<std::uint64_t>(y >> (8 * b)) & 0xffU;
      h *= 1099511628211ULL;
    }
  return fmt::format("{:016x}", h);
}

DatasetWriter::DatasetWriter(std::filesystem::path dir, DatasetMeta meta) : dir_(std::move(dir)), meta_(std::move(meta)) {
  meta_.splits.clear();
  fs::ensure_dir(dir_);
}

void DatasetWriter::begin_split(const std::string& name, std::int64_t expected_count) {
  NE_CHECK(!writer_, Error, "begin_split({}) while split {} is open", name, split_);
  split_ = name;
  labels_.clear();
  frames_.clear();
  names_.clear();
  writer_ = std::make_unique<npy::StreamWriter>(
      split_data_path(dir_, name), npy::DType::f32,
      std::vector<std::int64_t>{expected_count, meta_.channels, meta_.max_frames, meta_.joints(), meta_.persons});
}

void DatasetWriter::add(const float* sample, std::int64_t label, const std::string& sample_name) {
  NE_CHECK(writer_, Error, "add() outside a split");
  NE_CHECK(label >= 0 && label < meta_.num_classes, DataError, "sample {}: label {} not in 0..{}", sample_name, label,
           meta_.num_classes - 1);
  for (std::int64_t k = 0; k < static_cast<std::int64_t>(writer_->row_bytes() / sizeof(float)); ++k)
    NE_CHECK(std::isfinite(sample[k]), DataError, "sample {} ({}): non-finite value at flat offset {}", labels_.size(),
             sample_name, k);
  writer_->write_rows(sample, 1);
  labels_.push_back(label);
  frames_.push_back(count_valid_frames(sample, meta_.channels, meta_.max_frames, meta_.joints(), meta_.persons));
  names_.push_back(sample_name);
}

void DatasetWriter::end_split() {
  NE_CHECK(writer_, Error, "end_split() without begin_split()");
  writer_->commit();
  writer_.reset();
  npy::save(split_label_path(dir_, split_), labels_);
  npy::save(split_frames_path(dir_, split_), frames_);
  // Written when the samples have names, and (empty) for an empty split, so that every split of
  // a named dataset has its {split}_names.txt.
  bool have_names = names_.empty();
  for (auto& n : names_) have_names = have_names || !n.empty();
  if (have_names) {
    std::string text;
    for (auto& n : names_) text += n + "\n";
    fs::write_text_atomic(split_names_path(dir_, split_), text);
  }
  meta_.splits.push_back({split_, static_cast<std::int64_t>(labels_.size())});
}

void DatasetWriter::finish() {
  NE_CHECK(!writer_, Error, "finish() with split {} still open", split_);
  meta_.save(dir_);
}

}  // namespace ne::data
