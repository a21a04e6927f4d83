#pragma once
// The "pretrain" section of a TrainConfig: label-free contrastive pretraining (method "moco",
// methods/moco.h). Absent from a config = the defaults below; configs of the other methods never
// carry it (TrainConfig holds it as an optional section).
//
// Defaults, for small skeleton sets on the CPU (NW-UCLA: 1,020 training sequences):
//   queue 512        MoCo's FIFO of negative keys must stay well below the training set (the
//                    references' 32768 is for NTU's 40k sequences): with 1,020 sequences a queue
//                    of 512 holds keys of the last 8 batches of 64, so a sample's own older key
//                    is rarely among its negatives; 0 = in-batch negatives (the other keys of the
//                    batch, SimCLR-style) for very small sets
//   momentum 0.99    the references' 0.999 lets the key encoder follow the query encoder over
//                    ~1000 steps; an NW-UCLA epoch of batch 64 has 16 steps, so 0.999 would keep
//                    the keys near the random initialisation for 60 epochs; 0.99 (~100 steps,
//                    ~6 epochs) follows within the run
//   temperature 0.07, projection 256 -> 128 (SkeletonCLR / AimCLR's MoCo v2 head)
//   augmentations: see pretrain/views.h
#include <nlohmann/json.hpp>

namespace ne::train {

struct PretrainConfig {
  int queue = 512;             // negatives kept (0: in-batch negatives)
  double momentum = 0.99;      // key encoder: key = m * key + (1 - m) * query, per step
  double temperature = 0.07;   // InfoNCE
  int proj_hidden = 256;       // MLP projection head: feature_dim -> hidden -> ReLU -> out
  int proj_out = 128;
  double shear = 0.5;          // shear amplitude (SkeletonCLR 0.5); 0 = off
  int temporal_pad = 6;        // temporal crop, padding ratio (SkeletonCLR 6: T/6 reflected frames each side); 0 = off
  double rot_theta = 0.3;      // random rotation, radians per axis (AimCLR's rotation); 0 = off
  double joint_mask = 0.1;     // probability that a joint is zeroed over the whole sequence; 0 = off
  double axis_mask = 0.0;      // probability that one random coordinate axis is zeroed; 0 = off
  int knn_k = 20;              // kNN readout: neighbours
  int knn_every = 5;           // kNN readout every this many epochs (and at the last); 0 = only the last
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v("queue", s.queue), v("momentum", s.momentum), v("temperature", s.temperature), v("proj_hidden", s.proj_hidden),
        v("proj_out", s.proj_out), v("shear", s.shear), v("temporal_pad", s.temporal_pad), v("rot_theta", s.rot_theta),
        v("joint_mask", s.joint_mask), v("axis_mask", s.axis_mask), v("knn_k", s.knn_k), v("knn_every", s.knn_every);
  }
  void validate() const;  // ConfigError naming the key
};

}  // namespace ne::train
