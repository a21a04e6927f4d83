#pragma once
// Adjacency tensors built from a skeleton layout (0-based joints, inward (child, parent) edges).
//  - ctrgcn_graph: CTR-GCN/HD-GCN "spatial" A (3, V, V): identity, inward, outward; entry
//    [receiver, sender], each column divided by its sum.
//  - stgcn_graph: ST-GCN "spatial" partitioning (3, V, V) with max_hop 1, entry [sender,
//    receiver] (the opposite orientation), replicating the reference's hop distances (inf
//    beyond one hop).
//  - hdgcn_groups / hdgcn_graph: HD-GCN's hierarchy (L = groups - 1, 3, V, V).
#include <torch/torch.h>

#include <string>
#include <vector>

#include "common/skeleton_layout.h"

namespace ne::models {

torch::Tensor ctrgcn_graph(const SkeletonLayout& layout);
torch::Tensor stgcn_graph(const SkeletonLayout& layout);

struct HierarchyGroups {
  std::vector<std::vector<int>> groups;  // 0-based joints, G0 = centre of mass
  std::string source;                    // "ntu25 hand-chosen CoM 21" or "BFS depth from joint j"
};
// For the NTU-25 layout and com in {1, 2, 21} (1-based, as HD-GCN) the official hand-chosen
// groups. For any other graph (or com = 0 meaning "layout centre") groups are the BFS depth rings
// from the centre (com - 1 if given). Joints unreachable from the centre are an error.
HierarchyGroups hdgcn_groups(const SkeletonLayout& layout, int com);
// (L, 3, V, V): per adjacent group pair, identity on G_i U G_i+1, forward G_i -> G_i+1 and
// reverse G_i+1 -> G_i complete bipartite edges, column-normalised (identity not normalised).
torch::Tensor hdgcn_graph(const SkeletonLayout& layout, const std::vector<std::vector<int>>& groups);

}  // namespace ne::models
