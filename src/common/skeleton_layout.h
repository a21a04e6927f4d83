#pragma once
// A skeleton graph, shared by the data pipeline (bones) and the models (adjacency). All joint
// indices here are 0-based.
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne {

struct SkeletonLayout {
  std::string name;                               // "ntu25", "ucla20", "openpose18", "body25", or a dataset's own
  static constexpr int kMaxJoints = 1000;
  int num_joints = 0;
  int center = 0;                                 // centre joint (graph root)
  std::vector<std::pair<int, int>> inward;        // (child, parent) edges: child sends to parent
  std::vector<std::pair<int, int>> bone_pairs;    // (v1, v2): bone[v1] = joint[v1] - joint[v2]

  void validate(const std::string& what) const;   // throws DataError
  nlohmann::json to_json() const;                 // 0-based, with "index_base": 0
  static SkeletonLayout from_json(const nlohmann::json& j, const std::string& what);
  // Bone pairs for a tree: each child paired with its parent, the centre paired with itself.
  static std::vector<std::pair<int, int>> bones_from_edges(int num_joints, int center,
                                                           const std::vector<std::pair<int, int>>& inward);
};

SkeletonLayout ntu25_layout();   // Kinect v2, 25 joints, centre joint 21 (1-based)
SkeletonLayout ucla20_layout();  // Kinect v1 (NW-UCLA), 20 joints, centre joint 3 (1-based)
SkeletonLayout openpose18_layout();  // OpenPose COCO-18 (ST-GCN's Kinetics 'openpose' graph), centre 1 (neck, 0-based)
SkeletonLayout body25_layout();      // OpenPose BODY_25, centre 1 (neck, 0-based)
SkeletonLayout coco17_layout();      // COCO-17 (pyskl's 2D keypoints), centre 0 (nose)
SkeletonLayout layout_by_name(const std::string& name);  // "ntu25", "ucla20", "openpose18", "body25"

}  // namespace ne
