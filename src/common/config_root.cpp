#include "common/config_root.h"

#include <fmt/format.h>

#include "common/error.h"

namespace ne {
namespace sfs = std::filesystem;

namespace {

// An absolute, lexically normal path without a trailing separator (so that "/a/b/" == "/a/b").
sfs::path normal(const sfs::path& p) {
  std::error_code ec;
  sfs::path a = sfs::absolute(p, ec);
  if (ec) a = p;
  a = a.lexically_normal();
  if (!a.has_filename() && a.has_relative_path()) a = a.parent_path();
  return a;
}

sfs::path working_dir() {
  std::error_code ec;
  const auto cwd = sfs::current_path(ec);
  return ec ? sfs::path(".") : normal(cwd);
}

}  // namespace

ConfigRoot ConfigRoot::take(nlohmann::json& j, const sfs::path& file) {
  ConfigRoot r;
  r.file_ = file;
  const sfs::path cwd = working_dir();
  r.folder_ = file.empty() ? cwd : normal(file).parent_path();
  r.root_ = cwd;
  if (!j.is_object() || !j.contains("root")) return r;
  const std::string what = file.empty() ? std::string("config") : file.string();
  NE_CHECK(j["root"].is_string() && !j["root"].get<std::string>().empty(), ConfigError,
           "{}: \"root\" must be a folder name (relative to the config's folder {}), got {}", what, r.folder_.string(),
           j["root"].dump());
  r.key_ = j["root"].get<std::string>();
  j.erase("root");
  r.root_ = normal(r.folder_ / r.key_);
  std::error_code ec;
  NE_CHECK(sfs::is_directory(r.root_, ec) && !ec, ConfigError,
           "{}: \"root\" \"{}\" is not a folder: {} (resolved against the config's folder {})", what, r.key_,
           r.root_.string(), r.folder_.string());
  r.is_cwd_ = r.root_ == cwd || sfs::equivalent(r.root_, cwd, ec);
  return r;
}

std::string ConfigRoot::resolve(const std::string& p) const {
  if (p.empty() || is_cwd_ || sfs::path(p).is_absolute()) return p;
  return (root_ / p).lexically_normal().string();
}

void ConfigRoot::resolve_keys(nlohmann::json& j, const std::vector<std::string>& keys) const {
  for (const auto& key : keys) {
    nlohmann::json* at = &j;
    std::size_t from = 0;
    while (at && from <= key.size()) {
      const auto to = std::min(key.find('/', from), key.size());
      const std::string part = key.substr(from, to - from);
      at = at->is_object() && at->contains(part) ? &(*at)[part] : nullptr;
      from = to + 1;
    }
    if (at && at->is_string()) *at = resolve(at->get<std::string>());
  }
}

std::string ConfigRoot::explain(const std::string& p) const {
  std::string base;
  if (!key_.empty())
    base = fmt::format("relative paths in {} resolve against its \"root\" \"{}\" (from its folder {}): {}", file_.string(),
                       key_, folder_.string(), root_.string());
  else if (file_.empty())
    base = fmt::format("relative paths resolve against the working directory {}", root_.string());
  else
    base = fmt::format("{} has no \"root\" key, so its relative paths resolve against the working directory {}, not "
                       "its folder {}",
                       file_.string(), root_.string(), folder_.string());
  if (p.empty() || std::filesystem::path(p).is_absolute()) return base;
  return base + "; tried " + (root_ / p).lexically_normal().string();
}

const std::vector<std::string>& train_config_path_keys() {
  static const std::vector<std::string> keys = {"dataset", "out", "init_from", "method/small_loss_knn"};
  return keys;
}

const std::vector<std::string>& run_config_path_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k = {"dataset", "out", "pretrain/out", "pretrain/train/dataset"};
    for (const auto& t : train_config_path_keys()) k.push_back("train/" + t);  // its training recipe
    return k;
  }();
  return keys;
}

}  // namespace ne
