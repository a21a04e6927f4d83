#include "experiments/grid_config.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <type_traits>

#include <fmt/format.h>

#include "common/config_extends.h"
#include "common/config_root.h"
#include "common/error.h"
#include "common/json_util.h"
#include "common/vocabulary.h"

namespace ne::experiments {
namespace {

using nlohmann::json;

bool safe_name(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
  });
}

template <class T>
std::vector<T> list_of(const json& j, const char* key, const std::string& what, std::vector<T> fallback) {
  if (!j.contains(key)) return fallback;
  NE_CHECK(j[key].is_array() && !j[key].empty(), ConfigError, "{}: \"{}\" must be a non-empty list", what, key);
  std::vector<T> out;
  for (const auto& x : j[key]) {
    if constexpr (std::is_integral_v<T>)  // 1e84 as a seed: out of range, not a wrapped number
      NE_CHECK(x.is_number() && ne::json::fits_integer<T>(x), ConfigError, "{}: \"{}\" has a wrong entry {} (an integer in range)",
               what, key, x.dump());
    try {
      out.push_back(x.get<T>());
    } catch (const json::exception&) {
      throw ConfigError(fmt::format("{}: \"{}\" has a wrong entry {}", what, key, x.dump()));
    }
  }
  return out;
}

struct DatasetEntry {
  std::string name;
  json patch;
};
struct NoiseEntry {
  std::string type;
  double ratio = 0;
  json patch;  // further noise keys (variant, partner_prob, ...)
};

// The base run config (or {}) with the grid's "run" patch applied. The base's own relative paths
// resolve against its root, the grid's (its "base", and the paths in "run") against the grid's.
json read_base(const json& j, const std::string& what, const ConfigRoot& root) {
  json base = json::object();
  if (j.contains("base")) {
    const auto written = ne::json::get<std::string>(j, "base", what);
    const auto path = root.resolve(written);
    std::error_code ec;  // (the throwing exists() raises filesystem_error on e.g. a name too long)
    NE_CHECK(std::filesystem::exists(path, ec) && !ec, ConfigError, "{}: base run config {} does not exist{} ({})", what,
             written, ec ? " (" + ec.message() + ")" : "", root.explain(written));
    base = read_config(path);
    NE_CHECK(base.is_object(), ConfigError, "{}: base run config {} is not a JSON object", what, path);
    ConfigRoot::take(base, path).resolve_keys(base, run_config_path_keys());
  }
  if (j.contains("run")) {
    NE_CHECK(j["run"].is_object(), ConfigError, "{}: \"run\" must be an object (a patch of the base run config)", what);
    json patch = j["run"];
    root.resolve_keys(patch, run_config_path_keys());
    base.merge_patch(patch);
  }
  return base;
}

// "datasets": each a name and a run-config patch; absent: the base's dataset, named by its folder.
std::vector<DatasetEntry> read_datasets(const json& j, const json& base, const std::string& what,
                                        const ConfigRoot& root) {
  std::vector<DatasetEntry> datasets;
  if (j.contains("datasets")) {
    NE_CHECK(j["datasets"].is_array() && !j["datasets"].empty(), ConfigError, "{}: \"datasets\" must be a non-empty list",
             what);
    for (const auto& d : j["datasets"]) {
      NE_CHECK(d.is_object() && d.contains("name") && d["name"].is_string(), ConfigError,
               "{}: each dataset needs a \"name\" (and run-config keys such as \"dataset\"): {}", what, d.dump());
      DatasetEntry e{d["name"].get<std::string>(), d};
      e.patch.erase("name");
      root.resolve_keys(e.patch, run_config_path_keys());
      datasets.push_back(e);
    }
  } else {
    const std::string dir = base.value("dataset", std::string("data/synth"));
    datasets.push_back({std::filesystem::path(dir).filename().string(), json::object()});
  }
  std::set<std::string> seen;
  for (const auto& d : datasets) {
    NE_CHECK(safe_name(d.name), ConfigError, "{}: dataset name '{}' must use only letters, digits, '-', '_', '.'", what,
             d.name);
    NE_CHECK(seen.insert(d.name).second, ConfigError, "{}: dataset name '{}' appears twice", what, d.name);
  }
  return datasets;
}

// "backbones"; absent: the base's train.model.backbone (default ctrgcn).
std::vector<std::string> read_backbones(const json& j, const json& base, const std::string& what) {
  std::string base_backbone = "ctrgcn";
  if (base.contains("train") && base["train"].contains("model") && base["train"]["model"].contains("backbone"))
    base_backbone = base["train"]["model"]["backbone"].get<std::string>();
  const auto backbones = list_of<std::string>(j, "backbones", what, {base_backbone});
  for (const auto& b : backbones)
    NE_CHECK(safe_name(b), ConfigError, "{}: backbone '{}' is not a valid name", what, b);
  return backbones;
}

// The method groups the grid's methods belong to, each once, in the canonical order.
std::vector<std::string> method_groups(const std::vector<std::string>& methods, const std::string& what) {
  std::vector<std::string> groups;
  for (const auto& m : methods) {
    std::string grp;
    try {
      grp = method_group(m);
    } catch (const ConfigError& e) {
      throw ConfigError(what + ": " + e.what());
    }
    if (std::find(groups.begin(), groups.end(), grp) == groups.end()) groups.push_back(grp);
  }
  const std::vector<std::string> order = {"ce", "sop", "npc", "noiseerasar"};
  std::sort(groups.begin(), groups.end(), [&](auto& a, auto& b) {
    return std::find(order.begin(), order.end(), a) < std::find(order.begin(), order.end(), b);
  });
  return groups;
}

// "noise": {"type", "ratio", further noise keys}; ratio 0 is the clean setting.
std::vector<NoiseEntry> read_noises(const json& j, const std::string& what) {
  std::vector<NoiseEntry> noises;
  NE_CHECK(j.contains("noise") && j["noise"].is_array() && !j["noise"].empty(), ConfigError,
           "{}: \"noise\" must be a non-empty list of {{\"type\", \"ratio\"}} settings", what);
  for (const auto& n : j["noise"]) {
    NE_CHECK(n.is_object() && n.contains("type") && n["type"].is_string(), ConfigError,
             "{}: each noise setting needs a \"type\" (symmetric, asymmetric, instance or clean): {}", what, n.dump());
    NoiseEntry e{n["type"].get<std::string>(), 0.0, n};
    if (e.type != "clean") {
      NE_CHECK(n.contains("ratio") && n["ratio"].is_number(), ConfigError, "{}: noise setting {} needs a numeric \"ratio\"",
               what, n.dump());
      e.ratio = n["ratio"].get<double>();
      NE_CHECK(e.ratio >= 0 && e.ratio < 1, ConfigError, "{}: noise ratio {} must be in [0, 1)", what, e.ratio);
    }
    if (e.ratio == 0) e.type = "clean";
    noises.push_back(e);
  }
  return noises;
}

// One cell's complete run config: the base, its dataset's patch, then its coordinates.
json cell_config(const json& base, const DatasetEntry& d, const NoiseEntry& n, const GridCell& c,
                 const std::string& grid_name, const std::filesystem::path& out) {
  json cfg = base;
  cfg.merge_patch(d.patch);
  cfg["name"] = c.name;
  cfg["out"] = out.string();
  cfg["description"] = fmt::format("grid {} cell {}: {}", grid_name, c.index, c.name);
  cfg["train"]["seed"] = c.seed;
  cfg["train"]["model"]["backbone"] = c.backbone;
  if (n.type == "clean") {
    cfg.erase("noise");
  } else {
    json noise = cfg.contains("noise") && cfg["noise"].is_object() ? cfg["noise"] : json::object();
    noise.merge_patch(n.patch);
    noise["seed"] = c.seed;
    cfg["noise"] = noise;
  }
  cfg["methods"] = json::array({c.method});
  return cfg;
}

}  // namespace

std::string method_group(const std::string& m) {
  const bool grid_method = m == "ce" || m == "sop" || m == "npc" || m == "noiseerasar" || m == "coteach" || m == "ensemble";
  if (!grid_method)
    throw ConfigError(fmt::format("unknown grid method '{}' (valid: ce, sop, npc, coteach, ensemble, noiseerasar)", m));
  return vocab::method_group(m);
}

json GridCell::coords() const {
  return {{"dataset", dataset}, {"backbone", backbone}, {"noise_type", noise_type}, {"ratio", ratio},
          {"method", method},   {"seed", seed}};
}

GridConfig GridConfig::load(const std::filesystem::path& file, const std::filesystem::path& out) {
  std::error_code ec;
  NE_CHECK(std::filesystem::exists(file, ec) && !ec, ConfigError, "grid config {} does not exist{}", file.string(),
           ec ? " (" + ec.message() + ")" : "");
  return from_json(read_config(file), file.string(), out, file);
}

GridConfig GridConfig::from_json(json j, const std::string& what, const std::filesystem::path& out,
                                 const std::filesystem::path& file) {
  NE_CHECK(j.is_object(), ConfigError, "{}: a grid config is a JSON object", what);
  const ConfigRoot root = ConfigRoot::take(j, file);
  ne::json::check_keys(j, {"description", "name", "root", "base", "run", "datasets", "backbones", "methods", "noise", "seeds"},
                       what);
  GridConfig g;
  g.name = ne::json::get_or<std::string>(j, "name", g.name, what);
  g.description = ne::json::get_or<std::string>(j, "description", "", what);
  const json base = read_base(j, what, root);
  const auto datasets = read_datasets(j, base, what, root);
  const auto backbones = read_backbones(j, base, what);
  g.methods = list_of<std::string>(j, "methods", what, {"ce", "noiseerasar"});
  const auto groups = method_groups(g.methods, what);
  const auto noises = read_noises(j, what);
  const auto seeds = list_of<std::uint64_t>(j, "seeds", what, {1});
  for (auto s : seeds) NE_CHECK(s >= 1, ConfigError, "{}: seeds must be >= 1", what);

  // a 4 KB config can name a million cells: refuse before expanding (each cell is a whole run)
  const std::size_t total = datasets.size() * backbones.size() * noises.size() * seeds.size() * groups.size();
  NE_CHECK(total <= kMaxCells, ConfigError, "{}: the grid has {} cells ({} datasets x {} backbones x {} noise settings x {} seeds "
           "x {} method groups); at most {} are allowed", what, total, datasets.size(), backbones.size(), noises.size(),
           seeds.size(), groups.size(), kMaxCells);
  std::set<std::string> names;
  for (const auto& d : datasets)
    for (const auto& b : backbones)
      for (const auto& n : noises)
        for (auto s : seeds)
          for (const auto& m : groups) {
            GridCell c;
            c.index = g.cells.size();
            c.dataset = d.name;
            c.backbone = b;
            c.noise_type = n.type;
            c.ratio = n.ratio;
            c.method = m;
            c.seed = s;
            c.name = fmt::format("{}-{}-{}-{}-seed{}", d.name, b, vocab::noise_tag(n.type, n.ratio), m, s);
            c.config = cell_config(base, d, n, c, g.name, out);
            NE_CHECK(names.insert(c.name).second, ConfigError, "{}: two cells are both named {}", what, c.name);
            g.cells.push_back(std::move(c));
          }
  return g;
}

}  // namespace ne::experiments
