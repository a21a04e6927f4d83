#include "common/skeleton_layout.h"

#include <cstdlib>
#include <set>

#include "common/error.h"
#include "common/json_util.h"

namespace ne {

void SkeletonLayout::validate(const std::string& what) const {
  NE_CHECK(num_joints > 0 && num_joints <= kMaxJoints, DataError, "{}: joints must be in 1..{}, got {}", what, kMaxJoints,
           num_joints);
  NE_CHECK(center >= 0 && center < num_joints, DataError, "{}: centre joint {} out of range 0..{}", what, center,
           num_joints - 1);
  std::set<int> children;
  for (auto [a, b] : inward) {
    NE_CHECK(a >= 0 && a < num_joints && b >= 0 && b < num_joints, DataError,
             "{}: edge ({}, {}) out of range 0..{} (edges are 0-based)", what, a, b, num_joints - 1);
    NE_CHECK(a != b, DataError, "{}: self edge ({}, {}) in the edge list", what, a, b);
  }
  // One bone per joint, as the reference bone modality: bone[v] = joint[v] - joint[parent(v)],
  // the centre (or any root) paired with itself so its bone is zero.
  NE_CHECK(static_cast<int>(bone_pairs.size()) == num_joints, DataError,
           "{}: {} bone pairs for {} joints (one pair (v, parent) per joint, the centre paired with itself)", what,
           bone_pairs.size(), num_joints);
  std::set<int> firsts;
  for (auto [a, b] : bone_pairs) {
    NE_CHECK(a >= 0 && a < num_joints && b >= 0 && b < num_joints, DataError,
             "{}: bone pair ({}, {}) out of range 0..{}", what, a, b, num_joints - 1);
    NE_CHECK(firsts.insert(a).second, DataError, "{}: joint {} has two bone pairs", what, a);
  }
}

nlohmann::json SkeletonLayout::to_json() const {
  nlohmann::json j;
  j["name"] = name;
  j["index_base"] = 0;
  j["num_joints"] = num_joints;
  j["center"] = center;
  j["inward_edges"] = inward;
  j["bone_pairs"] = bone_pairs;
  return j;
}

SkeletonLayout SkeletonLayout::from_json(const nlohmann::json& j, const std::string& what) {
  SkeletonLayout l;
  try {
    NE_CHECK(j.contains("index_base"), DataError,
             "{}: index_base missing: say whether joint indices are 0-based (0) or 1-based (1)", what);
    // every index is checked to be a small integer before any arithmetic or allocation with it
    auto index = [&](const nlohmann::json& v, const char* field) {
      // (no std::abs: abs(INT_MIN) overflows and passed the bound)
      NE_CHECK(v.is_number_integer() && json::fits_integer<int>(v) && v.get<int>() >= -1000000 && v.get<int>() <= 1000000,
               DataError,
               "{}: {} must be an integer index, got {}", what, field, v.dump());
      return v.get<int>();
    };
    const int base = index(j.at("index_base"), "index_base");
    NE_CHECK(base == 0 || base == 1, DataError, "{}: index_base must be 0 or 1, got {}", what, base);
    l.name = j.value("name", std::string("custom"));
    l.num_joints = index(j.at("num_joints"), "num_joints");
    NE_CHECK(l.num_joints > 0 && l.num_joints <= kMaxJoints, DataError, "{}: joints must be in 1..{}, got {}", what,
             kMaxJoints, l.num_joints);
    l.center = index(j.at("center"), "center") - base;
    auto pairs = [&](const nlohmann::json& list, const char* field, std::vector<std::pair<int, int>>& out) {
      NE_CHECK(list.is_array(), DataError, "{}: {} must be a list of [a, b] pairs", what, field);
      for (auto& e : list) {
        NE_CHECK(e.is_array() && e.size() == 2, DataError, "{}: {} entry {} is not an [a, b] pair", what, field, e.dump());
        out.emplace_back(index(e[0], field) - base, index(e[1], field) - base);
      }
    };
    pairs(j.at("inward_edges"), "inward_edges", l.inward);
    if (j.contains("bone_pairs")) {
      pairs(j.at("bone_pairs"), "bone_pairs", l.bone_pairs);
    } else {
      l.bone_pairs = bones_from_edges(l.num_joints, l.center, l.inward);
    }
  } catch (const nlohmann::json::exception& e) {
    throw DataError(fmt::format("{}: bad skeleton graph: {}", what, e.what()));
  }
  l.validate(what);
  return l;
}

std::vector<std::pair<int, int>> SkeletonLayout::bones_from_edges(int num_joints, int center,
                                                                   const std::vector<std::pair<int, int>>& inward) {
  NE_CHECK(num_joints > 0 && num_joints <= kMaxJoints, DataError, "joints must be in 1..{}, got {}", kMaxJoints,
           num_joints);
  std::vector<int> parent(num_joints, -1);
  for (auto [c, p] : inward)
    if (c >= 0 && c < num_joints && parent[c] < 0) parent[c] = p;  // out-of-range edges: validate() names them
  std::vector<std::pair<int, int>> bones;
  for (int v = 0; v < num_joints; ++v) bones.emplace_back(v, v == center || parent[v] < 0 ? v : parent[v]);
  return bones;
}

SkeletonLayout ntu25_layout() {
  SkeletonLayout l;
  l.name = "ntu25";
  l.num_joints = 25;
  l.center = 20;
  // The 24 inward edges (child, parent), 1-based, as in CTR-GCN's graph/ntu_rgb_d.py.
  const int e[24][2] = {{1, 2},   {2, 21},  {3, 21},  {4, 3},   {5, 21},  {6, 5},   {7, 6},   {8, 7},
                        {9, 21},  {10, 9},  {11, 10}, {12, 11}, {13, 1},  {14, 13}, {15, 14}, {16, 15},
                        {17, 1},  {18, 17}, {19, 18}, {20, 19}, {22, 23}, {23, 8},  {24, 25}, {25, 12}};
  for (auto& p : e) l.inward.emplace_back(p[0] - 1, p[1] - 1);
  // The 25 bone pairs of the CTR-GCN feeder (bone 21 = (21, 21) is identically zero).
  const int b[25][2] = {{1, 2},   {2, 21},  {3, 21},  {4, 3},   {5, 21},  {6, 5},   {7, 6},
                        {8, 7},   {9, 21},  {10, 9},  {11, 10}, {12, 11}, {13, 1},  {14, 13},
                        {15, 14}, {16, 15}, {17, 1},  {18, 17}, {19, 18}, {20, 19}, {22, 23},
                        {21, 21}, {23, 8},  {24, 25}, {25, 12}};
  for (auto& p : b) l.bone_pairs.emplace_back(p[0] - 1, p[1] - 1);
  return l;
}

SkeletonLayout ucla20_layout() {
  SkeletonLayout l;
  l.name = "ucla20";
  l.num_joints = 20;
  l.center = 2;
  // CTR-GCN graph/ucla.py inward edges (child, parent), 1-based; centre joint 3.
  const int e[19][2] = {{1, 2},   {2, 3},   {4, 3},   {5, 3},   {6, 5},   {7, 6},   {8, 7},
                        {9, 3},   {10, 9},  {11, 10}, {12, 11}, {13, 1},  {14, 13}, {15, 14},
                        {16, 15}, {17, 1},  {18, 17}, {19, 18}, {20, 19}};
  for (auto& p : e) l.inward.emplace_back(p[0] - 1, p[1] - 1);
  // The UCLA bone pairs are the edges plus (3, 3): bone 3 is identically zero.
  l.bone_pairs = SkeletonLayout::bones_from_edges(l.num_joints, l.center, l.inward);
  return l;
}

namespace {
// A tree layout from its 0-based (child, parent) edges; bones pair each joint with its parent.
template <std::size_t E>
SkeletonLayout tree_layout(const char* name, int joints, int center, const int (&edges)[E][2]) {
  SkeletonLayout l;
  l.name = name;
  l.num_joints = joints;
  l.center = center;
  for (auto& p : edges) l.inward.emplace_back(p[0], p[1]);
  l.bone_pairs = SkeletonLayout::bones_from_edges(l.num_joints, l.center, l.inward);
  return l;
}
}  // namespace

SkeletonLayout openpose18_layout() {
  // ST-GCN's 'openpose' graph (net/utils/graph.py), 0-based (child, parent), centre 1 (neck).
  const int e[17][2] = {{4, 3}, {3, 2}, {7, 6},  {6, 5},  {13, 12}, {12, 11}, {10, 9}, {9, 8}, {11, 5},
                        {8, 2}, {5, 1}, {2, 1}, {0, 1}, {15, 0},  {14, 0},  {17, 15}, {16, 14}};
  return tree_layout("openpose18", 18, 1, e);
}

SkeletonLayout body25_layout() {
  // OpenPose's POSE_BODY_25_PAIRS_RENDER_GPU pairs oriented towards the neck, 0-based (child, parent).
  const int e[24][2] = {{8, 1},   {2, 1},   {5, 1},   {3, 2},   {4, 3},   {6, 5},   {7, 6},   {9, 8},
                        {10, 9},  {11, 10}, {12, 8},  {13, 12}, {14, 13}, {0, 1},   {15, 0},  {17, 15},
                        {16, 0},  {18, 16}, {19, 14}, {20, 19}, {21, 14}, {22, 11}, {23, 22}, {24, 11}};
  return tree_layout("body25", 25, 1, e);
}

SkeletonLayout coco17_layout() {
  SkeletonLayout l;
  l.name = "coco17";
  l.num_joints = 17;
  l.center = 0;
  // pyskl's 'coco' graph (pyskl/utils/graph.py), 0-based (child, parent), centre 0 (nose). Its bone
  // modality (JointToBone 'coco') pairs the hips with the nose, not with the shoulders as the graph does.
  const int e[16][2] = {{15, 13}, {13, 11}, {16, 14}, {14, 12}, {11, 5}, {12, 6}, {9, 7}, {7, 5},
                        {10, 8},  {8, 6},   {5, 0},   {6, 0},   {1, 0},  {3, 1},  {2, 0}, {4, 2}};
  for (auto& p : e) l.inward.emplace_back(p[0], p[1]);
  const int b[17][2] = {{0, 0}, {1, 0}, {2, 0}, {3, 1},  {4, 2},  {5, 0},   {6, 0},   {7, 5},  {8, 6},
                        {9, 7}, {10, 8}, {11, 0}, {12, 0}, {13, 11}, {14, 12}, {15, 13}, {16, 14}};
  for (auto& p : b) l.bone_pairs.emplace_back(p[0], p[1]);
  return l;
}

SkeletonLayout layout_by_name(const std::string& name) {
  if (name == "ntu25") return ntu25_layout();
  if (name == "ucla20") return ucla20_layout();
  if (name == "coco17") return coco17_layout();
  if (name == "openpose18") return openpose18_layout();
  if (name == "body25") return body25_layout();
  throw DataError(fmt::format("unknown skeleton layout '{}' (known: ntu25, ucla20, coco17, openpose18, body25)", name));
}

}  // namespace ne
