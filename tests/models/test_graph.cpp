#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "common/error.h"
#include "common/skeleton_layout.h"
#include "models/graph.h"

using namespace ne;
using namespace ne::models;

TEST_CASE("CTR-GCN spatial A on NTU-25: identity, inward 0/1, outward split by child count", "[unit][graph]") {
  auto A = ctrgcn_graph(ntu25_layout());
  REQUIRE(A.sizes() == torch::IntArrayRef({3, 25, 25}));
  REQUIRE(torch::equal(A[0], torch::eye(25)));
  // inward: parent 21 (idx 20) receives from child 2 (idx 1) with weight 1 ([receiver, sender])
  CHECK(A[1][20][1].item<float>() == 1.0f);
  CHECK(A[1].sum().item<float>() == 24.0f);
  // outward: joint 21 has 4 children -> 0.25; joint 1 (idx 0) has children 13, 17 -> 0.5
  CHECK(A[2][1][20].item<float>() == Approx(0.25));
  CHECK(A[2][12][0].item<float>() == Approx(0.5));
  CHECK(A[2][0][1].item<float>() == Approx(1.0));  // joint 2 -> its only child 1
  // columns of the outward matrix sum to 1 for every joint with children
  auto cs = A[2].sum(0);
  CHECK(cs[20].item<float>() == Approx(1.0));
}

TEST_CASE("ST-GCN spatial partition on NTU-25 replicates max_hop=1 distances", "[unit][graph]") {
  auto A = stgcn_graph(ntu25_layout());
  REQUIRE(A.sizes() == torch::IntArrayRef({3, 25, 25}));
  // root: diagonal 1/deg (deg includes the self loop): joint 21 (idx 20) has 4 neighbours -> 1/5
  CHECK(A[0][20][20].item<float>() == Approx(0.2));
  CHECK(A[0][3][3].item<float>() == Approx(0.5));  // joint 4: one neighbour
  // [sender, receiver]: centre 21 sending to its neighbour 2 (closer to the centre) -> A2
  CHECK(A[2][20][1].item<float>() == Approx(1.0 / 3));
  // neighbour 2 sending to the centre (farther) -> A1
  CHECK(A[1][1][20].item<float>() == Approx(0.2));
  // joints 4 and 3 are both beyond one hop of the centre: inf == inf -> "root" merged into A1
  CHECK(A[1][3][2].item<float>() > 0);
  CHECK(A[2][3][2].item<float>() == 0);
  // the three partitions together are the normalised adjacency (every column sums to 1)
  CHECK(torch::allclose(A.sum(0).sum(0), torch::ones(25)));
}

TEST_CASE("HD-GCN hierarchy: official NTU groups, BFS groups elsewhere", "[unit][graph]") {
  auto h = hdgcn_groups(ntu25_layout(), 21);
  REQUIRE(h.groups.size() == 7);
  CHECK(h.groups[0] == std::vector<int>{20});
  CHECK(h.groups[6] == std::vector<int>{15, 19});
  auto A = hdgcn_graph(ntu25_layout(), h.groups);
  REQUIRE(A.sizes() == torch::IntArrayRef({6, 3, 25, 25}));
  // layer 0 forward: joint 21 sends to its 4 group-1 joints, each weight 1/4
  CHECK(A[0][1][1][20].item<float>() == Approx(0.25));
  // layer 0 reverse: each of 2,3,5,9 sends to 21 with weight 1
  CHECK(A[0][2][20][1].item<float>() == Approx(1.0));
  CHECK(A[0][0].sum().item<float>() == 5.0f);  // identity on G0 U G1
  auto u = hdgcn_groups(ucla20_layout(), 0);
  CHECK(u.source.find("BFS") != std::string::npos);
  CHECK(u.groups[0] == std::vector<int>{2});
  int total = 0;
  for (auto& g : u.groups) total += static_cast<int>(g.size());
  CHECK(total == 20);
  SkeletonLayout broken = ucla20_layout();
  broken.name = "broken";
  broken.inward.pop_back();  // joint 20 disconnected
  CHECK_THROWS_AS(hdgcn_groups(broken, 0), ConfigError);
}
