#include "common/json_util.h"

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

void check_keys(const Json& j, std::initializer_list<const char*> allowed, const std::string& what) {
  NE_CHECK(j.is_object(), ConfigError, "{}: expected a JSON object", what);
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      throw ConfigError(fmt::format("{}: unknown key '{}' (valid: {})", what, it.key(), list));
    }
  }
}

}  // namespace ne::json
