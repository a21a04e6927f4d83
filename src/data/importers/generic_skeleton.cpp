#include "data/importers/generic_skeleton.h"

#include <algorithm>
#include <deque>
#include <map>
#include <numeric>
#include <set>

#include <fmt/format.h>

#include "common/error.h"
#include "common/json_util.h"
#include "data/importers/import_common.h"

namespace ne::data::import {
namespace {

using Json = nlohmann::json;

std::string edge_str(int a, int b, int base) { return fmt::format("[{}, {}]", a + base, b + base); }

// A joint number: an integer of modest size (checked before any arithmetic with it).
bool joint_number(const Json& v, int& out) {
  if (v.is_number_unsigned()) {
    if (v.get<std::uint64_t>() > 1000000) return false;
  } else if (v.is_number_integer()) {
    const auto x = v.get<std::int64_t>();
    if (x < -1000000 || x > 1000000) return false;
  } else {
    return false;
  }
  out = static_cast<int>(v.get<std::int64_t>());
  return true;
}

std::vector<std::pair<int, int>> read_pairs(const Json& sk, const char* key, int base, const std::string& w) {
  const auto& arr = sk.at(key);
  NE_CHECK(arr.is_array(), DataError, "{}: '{}' must be a list of [a, b] pairs", w, key);
  std::vector<std::pair<int, int>> out;
  for (std::size_t i = 0; i < arr.size(); ++i) {
    const auto& e = arr[i];
    int a = 0, b = 0;
    NE_CHECK(e.is_array() && e.size() == 2 && joint_number(e[0], a) && joint_number(e[1], b), DataError,
             "{}: {}[{}] must be a pair of joint numbers [a, b], got {}", w, key, i, e.dump());
    out.emplace_back(a - base, b - base);
  }
  return out;
}

// The manifest's skeleton. Either `inward_edges` (directed [child, parent] pairs: bone = child -
// parent, so every edge must point towards the centre) or `edges` (undirected pairs, oriented here
// breadth-first from the centre). Both must form one tree containing the centre; joints with no
// edge at all are allowed (zero bone). Errors name the edge as written (manifest numbering).
}  // namespace

Graph parse_skeleton(const Json& sk, const std::string& what) {
  const std::string w = what + ": skeleton";
  NE_CHECK(sk.is_object(), DataError, "{}: must be an object", w);
  json::check_keys(sk, {"name", "num_joints", "center", "index_base", "inward_edges", "edges", "bone_pairs"}, w);
  NE_CHECK(sk.contains("index_base"), DataError,
           "{}: index_base missing: say whether joint numbers are 0-based (0) or 1-based (1)", w);
  Graph g;
  g.base = json::get<int>(sk, "index_base", w);
  NE_CHECK(g.base == 0 || g.base == 1, DataError, "{}: index_base must be 0 or 1, got {}", w, g.base);
  const int base = g.base;
  auto& l = g.layout;
  l.name = json::get_or<std::string>(sk, "name", "custom", w);
  l.num_joints = json::get<int>(sk, "num_joints", w);
  const int V = l.num_joints;
  NE_CHECK(V >= 1 && V <= 1000, DataError, "{}: num_joints must be in 1..1000, got {}", w, V);
  const std::string range = fmt::format("{}..{} (num_joints {}, index_base {})", base, V - 1 + base, V, base);
  l.center = json::get<int>(sk, "center", w) - base;
  NE_CHECK(l.center >= 0 && l.center < V, DataError, "{}: centre joint {} out of range {}", w, l.center + base, range);
  const int C = l.center;
  const bool has_in = sk.contains("inward_edges"), has_un = sk.contains("edges");
  NE_CHECK(has_in != has_un, DataError,
           "{}: give {} 'inward_edges' (directed [child, parent] pairs pointing towards the centre) or 'edges' "
           "(undirected pairs, oriented breadth-first from the centre)",
           w, has_in ? "only one of" : "either");
  g.undirected = has_un;
  const char* key = has_un ? "edges" : "inward_edges";
  const auto edges = read_pairs(sk, key, base, w);
  auto name_edge = [&](std::size_t i) {
    return fmt::format("{}[{}] = {}", key, i, edge_str(edges[i].first, edges[i].second, base));
  };
  std::map<std::pair<int, int>, std::size_t> seen;  // unordered pair -> first edge index
  for (std::size_t i = 0; i < edges.size(); ++i) {
    auto [a, b] = edges[i];
    NE_CHECK(a >= 0 && a < V && b >= 0 && b < V, DataError, "{}: {} names a joint out of range {}", w, name_edge(i),
             range);
    NE_CHECK(a != b, DataError, "{}: {} joins joint {} to itself", w, name_edge(i), a + base);
    auto [it, fresh] = seen.emplace(std::make_pair(std::min(a, b), std::max(a, b)), i);
    NE_CHECK(fresh, DataError, "{}: {} joins the same joints as {}", w, name_edge(i), name_edge(it->second));
  }
  // Breadth-first depth from the centre over the undirected graph (-1: not connected).
  std::vector<std::vector<int>> adj(V);
  for (auto [a, b] : edges) adj[a].push_back(b), adj[b].push_back(a);
  std::vector<int> depth(V, -1), bfs_parent(V, -1);
  std::deque<int> q{C};
  depth[C] = 0;
  while (!q.empty()) {
    const int u = q.front();
    q.pop_front();
    for (int v : adj[u])
      if (depth[v] < 0) depth[v] = depth[u] + 1, bfs_parent[v] = u, q.push_back(v);
  }
  if (!g.undirected) {
    // A joint given two parents: no "keep the first". When the graph is a tree the reversed edge
    // is the one whose parent is farther from the centre.
    std::vector<int> parent(V, -1);
    std::vector<std::size_t> pedge(V, 0);
    for (std::size_t i = 0; i < edges.size(); ++i) {
      auto [c, p] = edges[i];
      if (parent[c] >= 0) {
        std::string hint;
        const int p0 = parent[c];
        if (depth[c] > 0 && (depth[p0] == depth[c] - 1) != (depth[p] == depth[c] - 1)) {
          const std::size_t bad = depth[p] == depth[c] - 1 ? pedge[c] : i;
          hint = fmt::format(": {} points away from the centre joint {} (write {})", name_edge(bad), C + base,
                             edge_str(edges[bad].second, edges[bad].first, base));
        }
        throw DataError(fmt::format("{}: joint {} has two parents, {} ({}) and {} ({}){}", w, c + base, p0 + base,
                                    name_edge(pedge[c]), p + base, name_edge(i), hint));
      }
      parent[c] = p;
      pedge[c] = i;
    }
  }
  // Cycles: in list order, the edge that joins two already-connected joints closes one.
  std::vector<int> uf(V);
  std::iota(uf.begin(), uf.end(), 0);
  auto find = [&](int x) {
    while (uf[x] != x) x = uf[x] = uf[uf[x]];
    return x;
  };
  for (std::size_t i = 0; i < edges.size(); ++i) {
    const int ra = find(edges[i].first), rb = find(edges[i].second);
    NE_CHECK(ra != rb, DataError, "{}: {} closes a cycle (joints {} and {} are already connected): the skeleton must be a tree",
             w, name_edge(i), edges[i].first + base, edges[i].second + base);
    uf[ra] = rb;
  }
  std::vector<int> unreached;
  for (int v = 0; v < V; ++v) {
    if (adj[v].empty() && v != C) g.isolated.push_back(v);
    else if (depth[v] < 0) unreached.push_back(v + base);
  }
  if (!unreached.empty()) {
    std::vector<std::string> s;
    for (int v : unreached) s.push_back(std::to_string(v));
    throw DataError(fmt::format("{}: joints {} are joined by edges but not connected to the centre joint {}: the edges must "
                                "form one tree containing the centre (a joint with no edge at all is allowed)",
                                w, join(s), C + base));
  }
  for (std::size_t i = 0; i < edges.size(); ++i) {
    auto [a, b] = edges[i];
    if (g.undirected) {
      l.inward.emplace_back(depth[a] > depth[b] ? a : b, depth[a] > depth[b] ? b : a);
    } else {
      // In a tree with one parent per joint and no cycle, an edge that points away from the
      // centre shows up as the centre (or the edge's parent) given a parent.
      NE_CHECK(depth[b] == depth[a] - 1, DataError,
               "{}: {} points away from the centre joint {}: inward edges are [child, parent] towards the centre "
               "(write {}, or give undirected 'edges')",
               w, name_edge(i), C + base, edge_str(b, a, base));
      l.inward.emplace_back(a, b);
    }
  }
  if (sk.contains("bone_pairs"))
    l.bone_pairs = read_pairs(sk, "bone_pairs", base, w);
  else
    l.bone_pairs = SkeletonLayout::bones_from_edges(V, C, l.inward);
  l.validate(w);
  return g;
}

std::string edges_str(const Graph& g) {
  std::vector<std::string> s;
  for (auto [c, par] : g.layout.inward) s.push_back(fmt::format("{}->{}", c + g.base, par + g.base));
  return s.empty() ? "none" : join(s);
}

}  // namespace ne::data::import
