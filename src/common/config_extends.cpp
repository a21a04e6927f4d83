#include "common/config_extends.h"

#include <algorithm>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "common/config_root.h"
#include "common/error.h"
#include "common/json_util.h"

namespace ne {
namespace sfs = std::filesystem;

namespace {

// The same file under two spellings ("configs/a.json", "./configs/../configs/a.json") is one link.
sfs::path identity(const sfs::path& p) {
  std::error_code ec;
  const auto c = sfs::weakly_canonical(p, ec);
  return ec ? sfs::absolute(p, ec).lexically_normal() : c;
}

std::string chain_text(const std::vector<sfs::path>& chain, const sfs::path& last) {
  std::string s;
  for (const auto& p : chain) s += p.string() + " -> ";
  return s + last.string();
}

nlohmann::json read_link(const sfs::path& file, std::vector<sfs::path>& chain) {
  const auto id = identity(file);
  NE_CHECK(std::find(chain.begin(), chain.end(), id) == chain.end(), ConfigError, "{}: \"extends\" makes a cycle: {}",
           chain.front().string(), chain_text(chain, id));
  NE_CHECK(static_cast<int>(chain.size()) < kMaxExtendsDepth, ConfigError,
           "{}: \"extends\" chain deeper than {} configs: {}", chain.front().string(), kMaxExtendsDepth,
           chain_text(chain, id));
  chain.push_back(id);
  auto j = json::read_file(file);
  if (!j.is_object() || !j.contains("extends")) return j;  // the config's own parser reports a non-object
  const auto& ext = j["extends"];
  NE_CHECK(ext.is_string() && !ext.get<std::string>().empty(), ConfigError,
           "{}: \"extends\" must be the path of the config it derives from (a string), got {}", file.string(),
           ext.dump());
  const std::string written = ext.get<std::string>();
  nlohmann::json for_root = j;  // take() consumes "root"; j keeps it for the merge
  const ConfigRoot root = ConfigRoot::take(for_root, file);
  const sfs::path base_path = root.resolve(written);
  std::error_code ec;
  NE_CHECK(sfs::is_regular_file(base_path, ec) && !ec, ConfigError,
           "{}: the config it extends, {}, does not exist ({})", file.string(), written, root.explain(written));
  nlohmann::json base = read_link(base_path, chain);
  NE_CHECK(base.is_object(), ConfigError, "{}: the config it extends, {}, is not a JSON object", file.string(),
           base_path.string());
  base.erase("root");  // read as if written here: this file's root, or none
  j.erase("extends");
  base.merge_patch(j);
  return base;
}

}  // namespace

nlohmann::json read_config(const sfs::path& file) {
  std::vector<sfs::path> chain;
  return read_link(file, chain);
}

}  // namespace ne
