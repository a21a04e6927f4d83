#include "data/meta.h"

#include "common/error.h"
#include "common/json_util.h"

namespace ne::data {

bool DatasetMeta::has_split(const std::string& s) const {
  for (const auto& sp : splits)
    if (sp.name == s) return true;
  return false;
}

const SplitMeta& DatasetMeta::split(const std::string& s) const {
  std::string known;
  for (const auto& sp : splits) {
    if (sp.name == s) return sp;
    known += (known.empty() ? "" : ", ") + sp.name;
  }
  throw DataError(fmt::format("dataset '{}' has no split '{}' (splits: {})", name, s, known));
}

void DatasetMeta::validate(const std::string& what) const {
  NE_CHECK(num_classes >= 2, DataError, "{}: num_classes must be >= 2, got {}", what, num_classes);
  NE_CHECK(class_names.empty() || static_cast<int>(class_names.size()) == num_classes, DataError,
           "{}: {} class names for {} classes", what, class_names.size(), num_classes);
  NE_CHECK(channels >= 1 && channels <= 16, DataError, "{}: channels must be 1..16, got {}", what, channels);
  NE_CHECK(coords >= 0 && coords <= channels && coords <= 3, DataError,
           "{}: coords (coordinate channels) must be 0..min(3, channels = {}), got {}", what, channels, coords);
  NE_CHECK(num_classes <= kMaxClasses, DataError, "{}: num_classes {} is absurd (limit {})", what, num_classes,
           kMaxClasses);
  NE_CHECK(max_frames >= 1 && max_frames <= kMaxFrames, DataError, "{}: max_frames must be 1..{}, got {}", what,
           kMaxFrames, max_frames);
  NE_CHECK(persons >= 1 && persons <= 8, DataError, "{}: persons must be 1..8, got {}", what, persons);
  NE_CHECK(!splits.empty(), DataError, "{}: no splits", what);
  for (const auto& s : splits) NE_CHECK(s.count >= 0, DataError, "{}: split {} has a negative count", what, s.name);
  layout.validate(what);
  // one sample (C x T x V x M float32) must stay a sane allocation: at most 2^28 floats (1 GiB)
  const std::int64_t sample = std::int64_t{channels} * max_frames * layout.num_joints * persons;
  NE_CHECK(sample <= (std::int64_t{1} << 28), DataError,
           "{}: one sample of C={} x T={} x V={} x M={} floats is absurdly large", what, channels, max_frames,
           layout.num_joints, persons);
}

nlohmann::json DatasetMeta::to_json() const {
  nlohmann::json j;
  j["format_version"] = kFormatVersion;
  j["name"] = name;
  j["num_classes"] = num_classes;
  j["class_names"] = class_names;
  j["channels"] = channels;
  j["max_frames"] = max_frames;
  j["joints"] = layout.num_joints;
  j["persons"] = persons;
  j["units"] = units;
  if (coords > 0) j["coords"] = coords;  // absent: min(channels, 3), as folders written before the key
  j["benchmark"] = benchmark;
  j["layout"] = {{"note", "tensor layout of {split}_data.npy"}, {"dims", "N, C, T, V, M"}};
  j["graph"] = layout.to_json();
  nlohmann::json sp = nlohmann::json::array();
  for (const auto& s : splits) sp.push_back({{"name", s.name}, {"count", s.count}});
  j["splits"] = sp;
  j["provenance"] = provenance;
  return j;
}

DatasetMeta DatasetMeta::from_json(const nlohmann::json& j, const std::string& what) {
  DatasetMeta m;
  int version = json::get<int>(j, "format_version", what);
  NE_CHECK(version == kFormatVersion, DataError, "{}: format_version {} is not supported (this build reads {})", what,
           version, kFormatVersion);
  m.name = json::get<std::string>(j, "name", what);
  m.num_classes = json::get<int>(j, "num_classes", what);
  m.class_names = json::get_or<std::vector<std::string>>(j, "class_names", {}, what);
  m.channels = json::get_or<int>(j, "channels", 3, what);
  m.max_frames = json::get<int>(j, "max_frames", what);
  m.persons = json::get<int>(j, "persons", what);
  m.units = json::get_or<std::string>(j, "units", "m", what);
  m.coords = json::get_or<int>(j, "coords", 0, what);
  m.benchmark = json::get_or<std::string>(j, "benchmark", "", what);
  NE_CHECK(j.contains("graph"), DataError, "{}: missing key 'graph'", what);
  m.layout = SkeletonLayout::from_json(j.at("graph"), what);
  int joints = json::get<int>(j, "joints", what);
  NE_CHECK(joints == m.layout.num_joints, DataError, "{}: joints = {} but the graph has {}", what, joints,
           m.layout.num_joints);
  NE_CHECK(j.contains("splits") && j.at("splits").is_array(), DataError, "{}: missing 'splits' array", what);
  for (const auto& s : j.at("splits"))
    m.splits.push_back({json::get<std::string>(s, "name", what), json::get<std::int64_t>(s, "count", what)});
  if (j.contains("provenance")) m.provenance = j.at("provenance");
  m.validate(what);
  return m;
}

DatasetMeta DatasetMeta::load(const std::filesystem::path& dir) {
  auto p = dir / "meta.json";
  NE_CHECK(std::filesystem::is_directory(dir), DataError, "dataset folder {} does not exist", dir.string());
  NE_CHECK(std::filesystem::exists(p), DataError, "{} is not a dataset folder: no meta.json", dir.string());
  return from_json(json::read_file(p), p.string());
}

void DatasetMeta::save(const std::filesystem::path& dir) const {
  validate(dir.string());
  json::write_file(dir / "meta.json", to_json());
}

std::filesystem::path split_data_path(const std::filesystem::path& dir, const std::string& split) {
  return dir / (split + "_data.npy");
}
std::filesystem::path split_label_path(const std::filesystem::path& dir, const std::string& split) {
  return dir / (split + "_label.npy");
}
std::filesystem::path split_names_path(const std::filesystem::path& dir, const std::string& split) {
  return dir / (split + "_names.txt");
}
std::filesystem::path split_frames_path(const std::filesystem::path& dir, const std::string& split) {
  return dir / (split + "_frames.npy");
}
std::filesystem::path noisy_label_path(const std::filesystem::path& dir, const std::string& name) {
  NE_CHECK(!name.empty() && name.find('/') == std::string::npos && name.front() != '.', ConfigError,
           "label name '{}' must be a plain file name (no '/', not starting with '.')", name);
  return dir / "labels" / (name + ".npy");
}

}  // namespace ne::data
