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

// The edges as read (0-based), with the manifest's key and numbering for messages.
struct Edges {
  const char* key;
  std::vector<std::pair<int, int>> list;
  int base;
  std::string w;  // "<manifest>: skeleton"
  std::string name(std::size_t i) const {
    return fmt::format("{}[{}] = {}", key, i, edge_str(list[i].first, list[i].second, base));
  }
};

// Every edge joins two different joints in range, and no two edges join the same joints.
void check_edges(const Edges& g, int V, const std::string& range) {
  std::map<std::pair<int, int>, std::size_t> seen;  // unordered pair -> first edge index
  for (std::size_t i = 0; i < g.list.size(); ++i) {
    auto [a, b] = g.list[i];
    NE_CHECK(a >= 0 && a < V && b >= 0 && b < V, DataError, "{}: {} names a joint out of range {}", g.w, g.name(i),
             range);
    NE_CHECK(a != b, DataError, "{}: {} joins joint {} to itself", g.w, g.name(i), a + g.base);
    auto [it, fresh] = seen.emplace(std::make_pair(std::min(a, b), std::max(a, b)), i);
    NE_CHECK(fresh, DataError, "{}: {} joins the same joints as {}", g.w, g.name(i), g.name(it->second));
  }
}

// Breadth-first depth from the centre C over the undirected graph adj (-1: not connected).
std::vector<int> depth_from(const std::vector<std::vector<int>>& adj, int C) {
  std::vector<int> depth(adj.size(), -1);
  std::deque<int> q{C};
  depth[C] = 0;
  while (!q.empty()) {
    const int u = q.front();
    q.pop_front();
    for (int v : adj[u])
      if (depth[v] < 0) depth[v] = depth[u] + 1, q.push_back(v);
  }
  return depth;
}

// Directed edges: a joint given two parents is an error (no "keep the first"). When the graph is a
// tree the reversed edge is the one whose parent is farther from the centre: the message says so.
void check_one_parent(const Edges& g, const std::vector<int>& depth, int C) {
  const std::size_t V = depth.size();
  std::vector<int> parent(V, -1);
  std::vector<std::size_t> pedge(V, 0);
  for (std::size_t i = 0; i < g.list.size(); ++i) {
    auto [c, p] = g.list[i];
    if (parent[c] >= 0) {
      std::string hint;
      const int p0 = parent[c];
      if (depth[c] > 0 && (depth[p0] == depth[c] - 1) != (depth[p] == depth[c] - 1)) {
        const std::size_t bad = depth[p] == depth[c] - 1 ? pedge[c] : i;
        hint = fmt::format(": {} points away from the centre joint {} (write {})", g.name(bad), C + g.base,
                           edge_str(g.list[bad].second, g.list[bad].first, g.base));
      }
      throw DataError(fmt::format("{}: joint {} has two parents, {} ({}) and {} ({}){}", g.w, c + g.base, p0 + g.base,
                                  g.name(pedge[c]), p + g.base, g.name(i), hint));
    }
    parent[c] = p;
    pedge[c] = i;
  }
}

// Cycles: in list order, the edge that joins two already-connected joints closes one.
void check_no_cycle(const Edges& g, int V) {
  std::vector<int> uf(V);
  std::iota(uf.begin(), uf.end(), 0);
  auto find = [&](int x) {
    while (uf[x] != x) x = uf[x] = uf[uf[x]];
    return x;
  };
  for (std::size_t i = 0; i < g.list.size(); ++i) {
    const int ra = find(g.list[i].first), rb = find(g.list[i].second);
    NE_CHECK(ra != rb, DataError, "{}: {} closes a cycle (joints {} and {} are already connected): the skeleton must be a tree",
             g.w, g.name(i), g.list[i].first + g.base, g.list[i].second + g.base);
    uf[ra] = rb;
  }
}

// Joints with no edge at all (other than the centre) are isolated (zero bone); joints joined by
// edges but not to the centre are an error. Returns the isolated ones.
std::vector<int> check_connected(const Edges& g, const std::vector<std::vector<int>>& adj,
                                 const std::vector<int>& depth, int C) {
  std::vector<int> isolated, unreached;
  for (int v = 0; v < static_cast<int>(adj.size()); ++v) {
    if (adj[v].empty() && v != C) isolated.push_back(v);
    else if (depth[v] < 0) unreached.push_back(v + g.base);
  }
  if (!unreached.empty()) {
    std::vector<std::string> s;
    for (int v : unreached) s.push_back(std::to_string(v));
    throw DataError(fmt::format("{}: joints {} are joined by edges but not connected to the centre joint {}: the edges must "
                                "form one tree containing the centre (a joint with no edge at all is allowed)",
                                g.w, join(s), C + g.base));
  }
  return isolated;
}

// The inward [child, parent] pairs: undirected edges oriented towards the centre; directed ones
// checked to point that way.
std::vector<std::pair<int, int>> inward_edges(const Edges& g, bool undirected, const std::vector<int>& depth, int C) {
  std::vector<std::pair<int, int>> inward;
  for (std::size_t i = 0; i < g.list.size(); ++i) {
    auto [a, b] = g.list[i];
    if (undirected) {
      inward.emplace_back(depth[a] > depth[b] ? a : b, depth[a] > depth[b] ? b : a);
    } else {
      // In a tree with one parent per joint and no cycle, an edge that points away from the
      // centre shows up as the centre (or the edge's parent) given a parent.
      NE_CHECK(depth[b] == depth[a] - 1, DataError,
               "{}: {} points away from the centre joint {}: inward edges are [child, parent] towards the centre "
               "(write {}, or give undirected 'edges')",
               g.w, g.name(i), C + g.base, edge_str(b, a, g.base));
      inward.emplace_back(a, b);
    }
  }
  return inward;
}

}  // namespace

// The manifest's skeleton. Either `inward_edges` (directed [child, parent] pairs: bone = child -
// parent, so every edge must point towards the centre) or `edges` (undirected pairs, oriented here
// breadth-first from the centre). Both must form one tree containing the centre; joints with no
// edge at all are allowed (zero bone). Errors name the edge as written (manifest numbering).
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
  const Edges edges{key, read_pairs(sk, key, base, w), base, w};
  check_edges(edges, V, range);
  std::vector<std::vector<int>> adj(V);
  for (auto [a, b] : edges.list) adj[a].push_back(b), adj[b].push_back(a);
  const auto depth = depth_from(adj, C);
  if (!g.undirected) check_one_parent(edges, depth, C);
  check_no_cycle(edges, V);
  g.isolated = check_connected(edges, adj, depth, C);
  l.inward = inward_edges(edges, g.undirected, depth, C);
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
