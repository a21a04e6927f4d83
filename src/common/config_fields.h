#pragma once
// Config sections declared once. A section is a struct with a static `fields` list naming each
// key and its member:
//
//   struct Foo {
//     int epochs = 10;
//     Bar bar;                       // a nested section (a JSON object)
//     std::optional<Baz> baz;        // a section that may be absent (absent = not set)
//     template <class S, class V>
//     static void fields(S& s, V&& v) { v("epochs", s.epochs), v("bar", s.bar), v("baz", s.baz); }
//   };
//
// From that one list come the JSON output (section_to_json), strict merging of a JSON object
// with unknown keys rejected with the nearest valid key suggested (merge_section), and the key
// list (section_keys). A section may flatten another one's fields into its own by calling that
// section's `fields` from its own. Enumerations are written and read by name through
// EnumNames<E> (enum_name / enum_parse), so a config holds enums, never strings to compare.
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/json_util.h"

namespace ne::config {

// Specialise per enum:  static constexpr const char* what;  static constexpr std::pair<E, const char*> all[];
template <class E>
struct EnumNames;

template <class E>
std::string enum_name(E e) {
  for (auto& [v, n] : EnumNames<E>::all)
    if (v == e) return n;
  return "?";
}

// ConfigError "unknown <what> 'x' (valid: a, b)" for a name not in the table.
template <class E>
E enum_parse(const std::string& s) {
  std::string valid;
  for (auto& [v, n] : EnumNames<E>::all) {
    if (s == n) return v;
    valid += (valid.empty() ? "" : ", ") + std::string(n);
  }
  throw ConfigError(fmt::format("unknown {} '{}' (valid: {})", EnumNames<E>::what, s, valid));
}

namespace detail {

struct AnyField {
  template <class U>
  void operator()(const char*, U&) const {}
};
template <class T, class = void>
struct is_section : std::false_type {};
template <class T>
struct is_section<T, std::void_t<decltype(T::fields(std::declval<T&>(), AnyField{}))>> : std::true_type {};
template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

struct KeyList {
  std::vector<std::string>& keys;
  template <class U>
  void operator()(const char* k, U&) const {
    keys.emplace_back(k);
  }
};

struct ToJson {
  nlohmann::json& j;
  template <class T>
  void operator()(const char* key, const T& x) const {
    if constexpr (is_optional<T>::value) {
      if (x) (*this)(key, *x);
    } else if constexpr (is_section<T>::value) {
      nlohmann::json sub = nlohmann::json::object();
      T::fields(x, ToJson{sub});
      j[key] = sub;
    } else {
      j[key] = x;
    }
  }
};

template <class T>
void merge(T& x, const nlohmann::json& j, const std::string& what);

struct Merge {
  const nlohmann::json& j;
  const std::string& what;
  template <class T>
  void operator()(const char* key, T& x) const {
    if (!j.contains(key)) return;
    const auto& v = j.at(key);
    const std::string w = what + ": " + key;
    if constexpr (is_optional<T>::value) {
      if (!x) x.emplace();
      merge_value(*x, v, w, key);
    } else {
      merge_value(x, v, w, key);
    }
  }
  template <class T>
  void merge_value(T& x, const nlohmann::json& v, const std::string& w, const char* key) const {
    if constexpr (is_section<T>::value) {
      merge(x, v, w);
    } else {
      if (!json::fits<T>(v))
        throw ConfigError(fmt::format("{}: key '{}': {} is not integral or out of range for it", what, key, v.dump()));
      try {
        x = v.get<T>();
      } catch (const nlohmann::json::exception&) {
        throw ConfigError(fmt::format("{}: key '{}' has the wrong type ({})", what, key, v.dump()));
      } catch (const ConfigError& e) {
        throw ConfigError(fmt::format("{}: key '{}': {}", what, key, e.what()));
      }
    }
  }
};

}  // namespace detail

template <class T>
std::vector<std::string> section_keys() {
  std::vector<std::string> keys;
  T probe{};
  T::fields(probe, detail::KeyList{keys});
  return keys;
}

template <class T>
nlohmann::json section_to_json(const T& x) {
  nlohmann::json j = nlohmann::json::object();
  T::fields(x, detail::ToJson{j});
  return j;
}

// Applies the keys present in j onto x; ConfigError "<what>: unknown key ..." / "wrong type".
template <class T>
void merge_section(T& x, const nlohmann::json& j, const std::string& what) {
  NE_CHECK(j.is_object(), ConfigError, "{}: expected a JSON object, got {}", what, j.dump());
  json::check_keys(j, section_keys<T>(), what);
  T::fields(x, detail::Merge{j, what});
}

namespace detail {
template <class T>
void merge(T& x, const nlohmann::json& j, const std::string& what) {
  merge_section(x, j, what);
}
}  // namespace detail

}  // namespace ne::config
