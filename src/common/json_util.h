#pragma once
// Strict JSON reading: files are parsed with errors that name the file, and typed getters name the
// key and expected type. Unknown keys can be rejected with check_keys().
#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"

namespace ne::json {
using Json = nlohmann::json;

Json read_file(const std::filesystem::path& path);                     // DataError on parse failure
void write_file(const std::filesystem::path& path, const Json& j);     // atomic, pretty-printed
// Throws ConfigError "<what>: unknown key 'x' (valid: a, b, c)" for keys not in `allowed`.
// The message suggests the nearest valid key when one is close ("did you mean 'epochs'?").
void check_keys(const Json& j, std::initializer_list<const char*> allowed, const std::string& what);
void check_keys(const Json& j, const std::vector<std::string>& allowed, const std::string& what);

template <class T>
T get(const Json& j, const char* key, const std::string& what) {
  if (!j.is_object() || !j.contains(key)) throw DataError(what + ": missing key '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw DataError(what + ": key '" + key + "' has the wrong type (" + j.at(key).dump() + ")");
  }
}
template <class T>
T get_or(const Json& j, const char* key, T fallback, const std::string& what) {
  return j.contains(key) ? get<T>(j, key, what) : fallback;
}

}  // namespace ne::json
