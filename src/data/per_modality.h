#pragma once
// One value per input modality: the experts of a run, their scores, their selections, the gate's
// weights, the CLI flags that name them. A PerModality iterates in the modality order (joint,
// bone, motion, bone_motion) whatever order its values were set in, so a loop over it is also the
// CM-MoE's expert order and the order of a batch's tensors. Torch-free.
#include <algorithm>
#include <array>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "data/kinds.h"

namespace ne::data {

// The streams of the NoiseEraSAR pipeline, in their order: one co-taught expert each, fused by
// the CM-MoE's gate. A run's `modalities` key lists a non-empty subset of them (check_streams).
inline constexpr std::array<Modality, 3> kStreams = {Modality::joint, Modality::bone, Modality::motion};

template <class T>
class PerModality {
 public:
  using Entry = std::pair<Modality, T>;
  PerModality() = default;
  PerModality(std::initializer_list<Entry> entries) {
    for (const auto& e : entries) set(e.first, e.second);
  }
  // Sets (or replaces) the value of m.
  T& set(Modality m, T value) {
    auto it = find_slot(m);
    if (it != items_.end() && it->first == m) return it->second = std::move(value);
    return items_.insert(it, Entry{m, std::move(value)})->second;
  }
  bool has(Modality m) const {
    auto it = find_slot(m);
    return it != items_.end() && it->first == m;
  }
  // The value of m; an Error naming m and the modalities held when there is none.
  const T& at(Modality m) const {
    auto it = find_slot(m);
    NE_CHECK(it != items_.end() && it->first == m, Error, "no {} value (modalities here: {})", modality_name(m),
             names(", "));
    return it->second;
  }
  T& at(Modality m) { return const_cast<T&>(static_cast<const PerModality&>(*this).at(m)); }
  std::size_t size() const { return items_.size(); }
  bool empty() const { return items_.empty(); }
  std::vector<Modality> modalities() const {
    std::vector<Modality> out;
    for (const auto& e : items_) out.push_back(e.first);
    return out;
  }
  // The values in modality order.
  std::vector<T> values() const {
    std::vector<T> out;
    for (const auto& e : items_) out.push_back(e.second);
    return out;
  }
  // "joint+bone+motion" (sep "+"), "joint, bone" (sep ", ")
  std::string names(const char* sep = "+") const {
    std::string s;
    for (const auto& e : items_) s += (s.empty() ? "" : sep) + std::string(modality_name(e.first));
    return s;
  }
  auto begin() { return items_.begin(); }
  auto end() { return items_.end(); }
  auto begin() const { return items_.begin(); }
  auto end() const { return items_.end(); }
  bool operator==(const PerModality& o) const { return items_ == o.items_; }

 private:
  typename std::vector<Entry>::const_iterator find_slot(Modality m) const {
    return std::lower_bound(items_.begin(), items_.end(), m,
                            [](const Entry& e, Modality x) { return static_cast<int>(e.first) < static_cast<int>(x); });
  }
  typename std::vector<Entry>::iterator find_slot(Modality m) {
    auto c = static_cast<const PerModality&>(*this).find_slot(m);
    return items_.begin() + (c - items_.cbegin());
  }
  std::vector<Entry> items_;  // ascending by modality
};

// A PerModality as a JSON object keyed by modality name ({"joint": ..., "bone": ...}).
template <class T>
void to_json(nlohmann::json& j, const PerModality<T>& p) {
  j = nlohmann::json::object();
  for (const auto& [m, v] : p) j[modality_name(m)] = v;
}

// "joint+bone+motion" (sep "+")
std::string modality_names(const std::vector<Modality>& ms, const char* sep = "+");
// The streams of a run (its `modalities` key): a non-empty list of joint, bone and motion, each
// at most once and in that order (the order of the stages, the ensemble's weights and the gate's
// experts). A ConfigError starting with `what` otherwise, naming what it got.
void check_streams(const std::vector<Modality>& ms, const std::string& what);

}  // namespace ne::data
