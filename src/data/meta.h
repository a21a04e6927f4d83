#pragma once
// meta.json: everything about a dataset folder except the arrays themselves.
//   {split}_data.npy  float32 (N, C, T, V, M) C-order  (ST-GCN/CTR-GCN layout)
//   {split}_label.npy int64 (N,)  true labels 0..K-1
//   {split}_frames.npy int32 (N,) valid frames per sample (optional; recounted when absent)
//   {split}_names.txt optional, one sample name per line
//   labels/<name>.npy (+ .json) noisy training labels written by `noiseerasar noise`
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/skeleton_layout.h"

namespace ne::data {

struct SplitMeta {
  std::string name;       // "train", "test", ...
  std::int64_t count = 0;
};

struct DatasetMeta {
  static constexpr int kFormatVersion = 1;
  static constexpr int kMaxClasses = 100000;  // sane maxima that validate() enforces
  static constexpr int kMaxFrames = 100000;
  std::string name;
  int num_classes = 0;
  std::vector<std::string> class_names;
  int channels = 3;
  // Coordinate channels (x, y[, z]); the channels after them are per-joint extras such as a pose
  // detector's score, which the rotation augmentation leaves alone. 0 (older folders): min(channels, 3).
  int coords = 0;
  int max_frames = 0;            // T of the stored arrays
  int persons = 1;               // M
  std::string units = "m";
  std::string benchmark;         // e.g. "xsub", "xview"
  SkeletonLayout layout;         // V = layout.num_joints
  std::vector<SplitMeta> splits;
  nlohmann::json provenance = nlohmann::json::object();

  int joints() const { return layout.num_joints; }
  int coord_channels() const { return coords > 0 ? coords : (channels < 3 ? channels : 3); }
  bool has_split(const std::string& s) const;
  const SplitMeta& split(const std::string& s) const;  // throws DataError listing the splits
  void validate(const std::string& what) const;        // throws DataError
  nlohmann::json to_json() const;
  static DatasetMeta from_json(const nlohmann::json& j, const std::string& what);
  static DatasetMeta load(const std::filesystem::path& dir);
  void save(const std::filesystem::path& dir) const;   // atomic
};

std::filesystem::path split_data_path(const std::filesystem::path& dir, const std::string& split);
std::filesystem::path split_label_path(const std::filesystem::path& dir, const std::string& split);
std::filesystem::path split_names_path(const std::filesystem::path& dir, const std::string& split);
std::filesystem::path split_frames_path(const std::filesystem::path& dir, const std::string& split);
// DIR/labels/NAME.npy; ConfigError unless NAME is a plain file name (no '/', no leading '.').
std::filesystem::path noisy_label_path(const std::filesystem::path& dir, const std::string& name);

}  // namespace ne::data
