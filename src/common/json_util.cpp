#include "common/json_util.h"

#include <algorithm>

#include "common/error.h"
#include "common/fs.h"

namespace ne::json {

Json read_file(const std::filesystem::path& path) {
  std::string text = fs::read_text(path);
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw DataError(fmt::format("{}: invalid JSON: {}", path.string(), e.what()));
  }
}

void write_file(const std::filesystem::path& path, const Json& j) { fs::write_text_atomic(path, j.dump(2) + "\n"); }

namespace {
// Levenshtein distance, for "did you mean" suggestions.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}
}  // namespace

void check_keys(const Json& j, const std::vector<std::string>& allowed, const std::string& what) {
  NE_CHECK(j.is_object(), ConfigError, "{}: expected a JSON object", what);
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(allowed.begin(), allowed.end(), it.key()) != allowed.end()) continue;
    std::string list, nearest;
    std::size_t best = std::string::npos;
    for (const auto& a : allowed) {
      list += (list.empty() ? "" : ", ") + a;
      const auto d = edit_distance(it.key(), a);
      if (d < best) best = d, nearest = a;
    }
    const bool close = !nearest.empty() && best <= std::max<std::size_t>(2, nearest.size() / 3);
    throw ConfigError(fmt::format("{}: unknown key '{}'{} (valid: {})", what, it.key(),
                                  close ? fmt::format(" (did you mean '{}'?)", nearest) : "", list));
  }
}

void check_keys(const Json& j, std::initializer_list<const char*> allowed, const std::string& what) {
  check_keys(j, std::vector<std::string>(allowed.begin(), allowed.end()), what);
}

}  // namespace ne::json
