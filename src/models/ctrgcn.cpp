#include "models/ctrgcn.h"

#include <torch/torch.h>

#include "models/graph.h"

namespace ne::models {

CtrGcnImpl::CtrGcnImpl(const TrunkOptions& o, const SkeletonLayout& layout)
    : TrunkClassifierImpl(o, [A = ctrgcn_graph(layout)](int, int64_t in, int64_t out) {
        return std::static_pointer_cast<GraphConvImpl>(std::make_shared<UnitGcnImpl>(in, out, A));
      }) {}

}  // namespace ne::models
