#include "models/graph.h"

#include <torch/torch.h>

#include <algorithm>
#include <limits>
#include <queue>

#include "common/error.h"

namespace ne::models {
namespace {

using Mat = std::vector<std::vector<double>>;

Mat zeros(int v) { return Mat(v, std::vector<double>(v, 0.0)); }

// Divides every column by its sum (columns summing to 0 stay 0): A . D^-1.
Mat normalize_columns(Mat a) {
  const int v = static_cast<int>(a.size());
  for (int c = 0; c < v; ++c) {
    double s = 0;
    for (int r = 0; r < v; ++r) s += a[r][c];
    if (s > 0)
      for (int r = 0; r < v; ++r) a[r][c] /= s;
  }
  return a;
}

torch::Tensor to_tensor(const std::vector<Mat>& mats) {
  const int64_t k = static_cast<int64_t>(mats.size()), v = static_cast<int64_t>(mats.at(0).size());
  auto t = torch::zeros({k, v, v}, torch::kFloat32);
  auto acc = t.accessor<float, 3>();
  for (int64_t i = 0; i < k; ++i)
    for (int64_t r = 0; r < v; ++r)
      for (int64_t c = 0; c < v; ++c) acc[i][r][c] = static_cast<float>(mats[i][r][c]);
  return t;
}

std::vector<std::vector<int>> neighbours(const SkeletonLayout& l) {
  std::vector<std::vector<int>> nb(l.num_joints);
  for (auto [a, b] : l.inward) {
    nb[a].push_back(b);
    nb[b].push_back(a);
  }
  return nb;
}

std::vector<int> bfs_depth(const SkeletonLayout& l, int root) {
  auto nb = neighbours(l);
  std::vector<int> depth(l.num_joints, -1);
  std::queue<int> q;
  depth[root] = 0;
  q.push(root);
  while (!q.empty()) {
    int u = q.front();
    q.pop();
    for (int w : nb[u])
      if (depth[w] < 0) {
        depth[w] = depth[u] + 1;
        q.push(w);
      }
  }
  return depth;
}

}  // namespace

torch::Tensor ctrgcn_graph(const SkeletonLayout& l) {
  l.validate("graph '" + l.name + "'");
  const int v = l.num_joints;
  Mat id = zeros(v), in = zeros(v), out = zeros(v);
  for (int i = 0; i < v; ++i) id[i][i] = 1;
  // edge (sender i -> receiver j) sets [j][i]; inward edges are (child, parent).
  for (auto [c, p] : l.inward) {
    in[p][c] = 1;
    out[c][p] = 1;
  }
  return to_tensor({id, normalize_columns(in), normalize_columns(out)});
}

torch::Tensor stgcn_graph(const SkeletonLayout& l) {
  l.validate("graph '" + l.name + "'");
  const int v = l.num_joints;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Hop distance with max_hop = 1, exactly as the reference: 0 on the diagonal, 1 between
  // neighbours, infinity otherwise (so "distance to the centre" is inf beyond one hop).
  Mat hop(v, std::vector<double>(v, kInf));
  for (int i = 0; i < v; ++i) hop[i][i] = 0;
  for (auto [a, b] : l.inward) {
    hop[a][b] = 1;
    hop[b][a] = 1;
  }
  Mat adj = zeros(v);
  for (int i = 0; i < v; ++i)
    for (int j = 0; j < v; ++j)
      if (hop[i][j] <= 1) adj[i][j] = 1;
  Mat norm = normalize_columns(adj);
  const int ctr = l.center;
  Mat root = zeros(v), close = zeros(v), further = zeros(v);
  for (int i = 0; i < v; ++i)
    for (int j = 0; j < v; ++j) {
      if (hop[j][i] == 0) {
        root[j][i] = norm[j][i];
      } else if (hop[j][i] == 1) {
        // inf == inf counts as "equal distance" (root) as in numpy; it is merged with "close".
        if (hop[j][ctr] == hop[i][ctr] || hop[j][ctr] > hop[i][ctr])
          close[j][i] = norm[j][i];
        else
          further[j][i] = norm[j][i];
      }
    }
  return to_tensor({root, close, further});
}

HierarchyGroups hdgcn_groups(const SkeletonLayout& l, int com) {
  l.validate("graph '" + l.name + "'");
  HierarchyGroups h;
  if (l.name == "ntu25" && l.num_joints == 25 && (com == 0 || com == 1 || com == 2 || com == 21)) {
    // HD-GCN graph/tools.py get_groups, 1-based.
    std::vector<std::vector<int>> g1;
    if (com == 2)
      g1 = {{2}, {1, 21}, {13, 17, 3, 5, 9}, {14, 18, 4, 6, 10}, {15, 19, 7, 11}, {16, 20, 8, 12}, {22, 23, 24, 25}};
    else if (com == 1)
      g1 = {{1}, {2, 13, 17}, {14, 18, 21}, {3, 5, 9, 15, 19}, {4, 6, 10, 16, 20}, {7, 11}, {8, 12, 22, 23, 24, 25}};
    else
      g1 = {{21}, {2, 3, 5, 9}, {4, 6, 10, 1}, {7, 11, 13, 17}, {8, 12, 14, 18}, {22, 23, 24, 25, 15, 19}, {16, 20}};
    for (auto& g : g1) {
      std::vector<int> z;
      for (int j : g) z.push_back(j - 1);
      h.groups.push_back(z);
    }
    h.source = fmt::format("ntu25 hand-chosen groups, CoM {}", com == 0 ? 21 : com);
    return h;
  }
  const int root = com == 0 ? l.center : com - 1;
  NE_CHECK(root >= 0 && root < l.num_joints, ConfigError, "hdgcn: centre of mass {} out of range 1..{}", com,
           l.num_joints);
  auto depth = bfs_depth(l, root);
  int dmax = 0;
  for (int j = 0; j < l.num_joints; ++j) {
    NE_CHECK(depth[j] >= 0, ConfigError, "hdgcn: joint {} (0-based) of graph '{}' is not connected to the centre {}",
             j, l.name, root);
    dmax = std::max(dmax, depth[j]);
  }
  NE_CHECK(dmax >= 1, ConfigError, "hdgcn: graph '{}' needs at least two BFS depth levels", l.name);
  h.groups.assign(dmax + 1, {});
  for (int j = 0; j < l.num_joints; ++j) h.groups[depth[j]].push_back(j);
  h.source = fmt::format("BFS depth rings from joint {} (1-based) of graph '{}'", root + 1, l.name);
  return h;
}

torch::Tensor hdgcn_graph(const SkeletonLayout& l, const std::vector<std::vector<int>>& groups) {
  const int v = l.num_joints;
  NE_CHECK(groups.size() >= 2, ConfigError, "hdgcn: need at least 2 joint groups, got {}", groups.size());
  std::vector<torch::Tensor> layers;
  for (size_t i = 0; i + 1 < groups.size(); ++i) {
    Mat id = zeros(v), fwd = zeros(v), rev = zeros(v);
    for (int j : groups[i]) id[j][j] = 1;
    for (int j : groups[i + 1]) id[j][j] = 1;
    for (int s : groups[i])
      for (int r : groups[i + 1]) {
        fwd[r][s] = 1;  // sender s in G_i, receiver r in G_i+1
        rev[s][r] = 1;  // sender r in G_i+1, receiver s in G_i
      }
    layers.push_back(to_tensor({id, normalize_columns(fwd), normalize_columns(rev)}));
  }
  return torch::stack(layers);
}

}  // namespace ne::models
