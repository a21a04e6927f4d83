#pragma once
// The two augmented views of label-free pretraining (SkeletonCLR / AimCLR family), applied per
// sample to a batch (N, C, T, V, M) of the training loader's un-augmented sequences (the loader's
// centre crop resized to the window, every frame valid). In this order, each one off at 0:
//   temporal crop  (SkeletonCLR, padding ratio 6) the sequence reflected by T/ratio frames at
//                  both ends, then a random window of T frames: a shift of up to T/ratio frames
//                  that keeps the length, so no frame is interpolated
//   shear          (SkeletonCLR, amplitude 0.5) x' = S x per coordinate vector, S with unit
//                  diagonal and off-diagonal entries ~ U(-a, a): the view-point and body-shape
//                  change the references rely on most (SkeletonCLR's two augmentations are
//                  temporal crop and shear, and they reach most of AimCLR's accuracy)
//   rotation       (AimCLR's "extreme" rotation, data/augment.h random_rotate) angles ~ U(-theta, theta)
//   joint mask     (AimCLR's spatial mask) each joint zeroed over the whole sequence with probability p
//   axis mask      (AimCLR's axis mask) with probability p one random coordinate axis zeroed
// Gaussian noise / blur and flips are left out: the CTR-GCN feeders do not use them and on small
// sets they mostly slow the contrastive task down. Shear and rotation act on 2- or 3-coordinate
// inputs (other channel counts skip them). They are linear maps of each frame's coordinates, so on
// the bone and motion modalities (differences of joints) they equal the same augmentation of the
// joints; the temporal crop commutes with bones; the masks zero the modality's own entries.
// Every draw of sample i comes from rngs[i] (seeded per sample and view by the caller).
#include <torch/torch.h>

#include <vector>

#include "common/rng.h"
#include "train/pretrain_config.h"

namespace ne::train {

torch::Tensor temporal_crop(const torch::Tensor& x, int pad_ratio, Rng& rng);  // one sample (1, C, T, V, M); 1 draw
torch::Tensor shear(const torch::Tensor& x, double amplitude, Rng& rng);       // one sample; C*(C-1) draws
torch::Tensor axis_mask(const torch::Tensor& x, double p, Rng& rng);           // one sample; 1 or 2 draws
// The whole chain, sample i drawing from rngs[i].
torch::Tensor augment_view(const torch::Tensor& x, const PretrainConfig& p, std::vector<Rng>& rngs);

}  // namespace ne::train
