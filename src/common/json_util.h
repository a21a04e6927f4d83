#pragma once
// Strict JSON reading: files are parsed with errors that name the file, and typed getters name the
// key and expected type. Unknown keys can be rejected with check_keys().
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <string>
#include <type_traits>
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

// Whether number v fits integer type T (a float only when it is integral): nlohmann's get<int>
// of 1e300 or of 2^40 would convert out of range (undefined for a float).
template <class T>
bool fits_integer(const Json& v) {
  static_assert(std::is_integral_v<T>);
  if (v.is_number_unsigned()) return v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<T>::max());
  if (v.is_number_integer()) {
    const auto x = v.get<std::int64_t>();
    return x >= 0 ? static_cast<std::uint64_t>(x) <= static_cast<std::uint64_t>(std::numeric_limits<T>::max())
                  : std::is_signed_v<T> && x >= static_cast<std::int64_t>(std::numeric_limits<T>::min());
  }
  if (v.is_number_float()) {
    const double x = v.get<double>();
    // the bounds are exact powers of two in double; NaN fails both comparisons
    return x == std::floor(x) && x >= static_cast<double>(std::numeric_limits<T>::min()) &&
           x < 2.0 * static_cast<double>(std::numeric_limits<T>::max() / 2 + 1);
  }
  return true;  // not a number: get<T> reports the wrong type
}

template <class T>
struct is_vector : std::false_type {};
template <class U, class A>
struct is_vector<std::vector<U, A>> : std::true_type {};

// Whether JSON value v converts to T without leaving T's range (nlohmann's get<int> of 1e300 is
// undefined behaviour), element by element for a vector; a value of the wrong kind passes here and
// fails get<T> with "wrong type". (No config key or file field is a float: doubles hold any JSON
// number.)
template <class T>
bool fits(const Json& v) {
  if constexpr (std::is_same_v<T, bool>) {
    return true;
  } else if constexpr (std::is_integral_v<T>) {
    return fits_integer<T>(v);
  } else if constexpr (is_vector<T>::value) {
    if (!v.is_array()) return true;
    for (const auto& e : v)
      if (!fits<typename T::value_type>(e)) return false;
    return true;
  } else {
    return true;
  }
}

template <class T>
T get(const Json& j, const char* key, const std::string& what) {
  if (!j.is_object() || !j.contains(key)) throw DataError(what + ": missing key '" + key + "'");
  if (!fits<T>(j.at(key)))
    throw DataError(what + ": key '" + key + "' is not an integer in range (" + j.at(key).dump() + ")");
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
