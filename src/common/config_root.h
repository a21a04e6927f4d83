#pragma once
// Paths inside a config file (a run's "dataset" and "out", a grid's "base", ...): a relative path
// resolves against the config's root. The root is its "root" key, a folder given relative to the
// config file's own folder (the shipped configs/*.json say "root": "..", the repository), or,
// without that key, the working directory. A path whose root is the working directory is kept as
// written, so a config used from the repository reads exactly as before (same run directories,
// same stage identities); from elsewhere it becomes the absolute path under the root. Paths given
// on the command line (--config, --out, ...) stay relative to the working directory.
// docs/configs.md. Torch-free.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne {

class ConfigRoot {
 public:
  // The root of config j read from `file` (empty: a config not read from a file; its folder is
  // the working directory). Takes the "root" key out of j; ConfigError when it is not a string or
  // does not name a folder.
  static ConfigRoot take(nlohmann::json& j, const std::filesystem::path& file);
  // p as it is to be used: unchanged when empty, absolute, or when the root is the working directory.
  std::string resolve(const std::string& p) const;
  // Resolves the strings at each of `keys` in j ("pretrain/out": j["pretrain"]["out"]); a key that
  // is absent or not a string is left alone (the config's parser reports a wrong type).
  void resolve_keys(nlohmann::json& j, const std::vector<std::string>& keys) const;
  // For an error about path p: the base relative paths resolved against and why, naming the
  // config's folder and the root or working directory, then, for a relative p, the path tried.
  std::string explain(const std::string& p) const;

 private:
  std::filesystem::path file_, folder_, root_;  // folder_ and root_ absolute
  std::string key_;                             // the "root" value as written; empty: none
  bool is_cwd_ = true;                          // root_ is the working directory
};

// The keys of a training config (`train --config`, and of `select`, `moe`, `eval`: TrainConfig)
// that hold paths.
const std::vector<std::string>& train_config_path_keys();
// The keys of a run config (`run --config`, a grid's base and its patches) that hold paths.
const std::vector<std::string>& run_config_path_keys();

}  // namespace ne
