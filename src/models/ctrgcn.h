#pragma once
// CTR-GCN (Uason-Chen/CTR-GCN model/ctrgcn.py `Model`): the 10-unit trunk with unit_gcn blocks
// on the CTR-GCN spatial graph. NTU-60 (V 25, M 2, K 60, 3 channels): 1,446,672 parameters.
#include <torch/torch.h>

#include "common/skeleton_layout.h"
#include "models/trunk.h"

namespace ne::models {

struct CtrGcnImpl : TrunkClassifierImpl {
  CtrGcnImpl(const TrunkOptions& o, const SkeletonLayout& layout);
};
TORCH_MODULE(CtrGcn);
using CTRGCN = CtrGcn;

}  // namespace ne::models
