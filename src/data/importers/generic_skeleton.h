#pragma once
// The generic importer's skeleton graph (manifest "skeleton"): directed `inward_edges` checked to
// point towards the centre (two parents, cycles, edges away from the centre, joints out of range
// or unconnected are errors naming the edge in the manifest's numbering), or undirected `edges`
// oriented breadth-first from the centre; then the SkeletonLayout the dataset stores.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/skeleton_layout.h"

namespace ne::data::import {

struct Graph {
  SkeletonLayout layout;
  int base = 0;               // the manifest's index_base (messages use the manifest's numbering)
  bool undirected = false;    // given as 'edges' and oriented here
  std::vector<int> isolated;  // 0-based joints without any edge (their bone is zero)
};

// `what` names the manifest in every error.
Graph parse_skeleton(const nlohmann::json& sk, const std::string& what);
// "2->1, 3->2, ..." in the manifest's numbering
std::string edges_str(const Graph& g);

}  // namespace ne::data::import
