#pragma once
// The report's per-setting detail: for each (dataset, backbone, noise setting) every row of the
// runs' summaries (method, modality, model selection) with mean ± std over seeds and each seed's
// value, the global selection's precision/recall, and each run's wall time per stage.
#include <string>
#include <vector>

#include "experiments/report_collect.h"

namespace ne::experiments {

std::string detail_markdown(const std::vector<RunInfo>& runs);

}  // namespace ne::experiments
