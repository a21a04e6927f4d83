#pragma once
// The default recipe of `noiseerasar pretrain` (and of a pipeline's pretrain stage): a
// TrainConfig for method moco that flags and config files then override.
//   SGD lr 0.1, momentum 0.9 (no Nesterov), weight decay 1e-4: SkeletonCLR / AimCLR's optimiser
//   cosine to 1e-3 x lr after a 2-epoch warm-up: no step epochs to tune for a new set size
//   batch 64: the references use 256; 64 keeps a CPU step short and gives 16 steps per NW-UCLA
//     epoch, with the queue (512 = 8 batches) supplying the negatives a small batch lacks
//   window 50 frames (SkeletonCLR's 50), data.repeat 1, val_fraction 0 (no label-stratified hold-out)
//   epochs 50: a CPU budget (the references train 300 epochs on NTU); pretrain.knn_every shows
//     when the kNN readout stops improving
//   the pretrain section: train/pretrain_config.h's defaults (queue 512, momentum 0.99,
//     temperature 0.07, head 256 -> 128, shear 0.5, temporal padding ratio 6, rotation 0.3,
//     joint mask 0.1)
#include "train/config.h"

namespace ne::train {

TrainConfig pretrain_defaults();

}  // namespace ne::train
