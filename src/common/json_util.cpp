#include "common/json_util.h"

#include <algorithm>

#include "common/error.h"
#include "common/fs.h"

namespace ne::json {

namespace {
// The deepest nesting read_file accepts. nlohmann parses iteratively, but copying, comparing and
// dumping a value recurse once per level: a file of 100,000 '[' would overflow the stack there.
constexpr int kMaxDepth = 512;

// The nesting depth of JSON text, skipping strings; stops counting at the first level past limit.
int nesting_depth(const std::string& text, int limit) {
  int depth = 0, deepest = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size() && deepest <= limit; ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}
}  // namespace

Json read_file(const std::filesystem::path& path) {
  std::string text = fs::read_text(path);
  NE_CHECK(nesting_depth(text, kMaxDepth) <= kMaxDepth, DataError, "{}: invalid JSON: nested deeper than {} levels",
           path.string(), kMaxDepth);
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range for a number beyond double ("1e999": fuzz_meta, fuzz_nw_ucla)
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
