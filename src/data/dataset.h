#pragma once
// Read access to a dataset folder: meta.json plus memory-mapped split arrays. Nothing is read
// into RAM but the labels; sample data stays in the page cache and is copied per batch.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/npy.h"
#include "data/meta.h"

namespace ne::data {

class Split {
 public:
  Split(const std::filesystem::path& dir, const DatasetMeta& meta, const std::string& name);
  const std::string& name() const { return name_; }
  std::int64_t size() const { return static_cast<std::int64_t>(labels_.size()); }
  std::int64_t sample_floats() const { return sample_floats_; }  // C*T*V*M
  const float* sample(std::int64_t i) const { return data_->row<float>(i); }
  // Copies sample i into dst (sample_floats() floats), checking it is finite.
  void copy_sample(std::int64_t i, float* dst) const;
  void release(std::int64_t i) const { data_->release_rows(i, i + 1); }
  const std::vector<std::int64_t>& labels() const { return labels_; }   // true labels
  // Valid frames per sample ({split}_frames.npy, written with the data; counted if absent).
  const std::vector<std::int32_t>& frames() const { return frames_; }
  const std::vector<std::string>& names() const { return names_; }      // may be empty
  const npy::MappedArray& array() const { return *data_; }

 private:
  std::string name_;
  std::unique_ptr<npy::MappedArray> data_;
  std::vector<std::int64_t> labels_;
  std::vector<std::string> names_;
  std::vector<std::int32_t> frames_;
  std::int64_t sample_floats_ = 0;
};

class Dataset {
 public:
  explicit Dataset(std::filesystem::path dir);
  const DatasetMeta& meta() const { return meta_; }
  const std::filesystem::path& dir() const { return dir_; }
  const Split& split(const std::string& name) const;  // opened on first use
  // Noisy training labels written by `noiseerasar noise` (labels/<name>.npy), checked against the split.
  // labels/<label_name>.npy for a split. When its report (<label_name>.json) records the fingerprint
  // of the true labels it was made from, a label file left from an older dataset in the same folder
  // is refused.
  std::vector<std::int64_t> noisy_labels(const std::string& label_name, const std::string& split = "train") const;

 private:
  std::filesystem::path dir_;
  DatasetMeta meta_;
  mutable std::map<std::string, std::unique_ptr<Split>> splits_;
};

// Writes a dataset folder: streams each split's samples, then meta.json last, so a folder with a
// meta.json is always complete.
// Fingerprint (FNV-1a, hex) of a label vector: ties a noisy-label file to the true labels it was made from.
std::string labels_fingerprint(const std::vector<std::int64_t>& labels);

class DatasetWriter {
 public:
  DatasetWriter(std::filesystem::path dir, DatasetMeta meta);
  void begin_split(const std::string& name, std::int64_t expected_count = npy::StreamWriter::kOpenRows);
  void add(const float* sample, std::int64_t label, const std::string& sample_name = "");
  void end_split();
  void finish();  // writes meta.json with the split counts
  const DatasetMeta& meta() const { return meta_; }

 private:
  std::filesystem::path dir_;
  DatasetMeta meta_;
  std::string split_;
  std::unique_ptr<npy::StreamWriter> writer_;
  std::vector<std::int64_t> labels_;
  std::vector<std::int32_t> frames_;
  std::vector<std::string> names_;
};

}  // namespace ne::data
