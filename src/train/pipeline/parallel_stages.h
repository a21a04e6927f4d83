#pragma once
// `run --jobs J`: the pipeline's independent training stages (ce-joint, the SOP baseline, the
// co-teaching pair of each modality) at once, J child processes of `run --only-stage NAME` with
// the threads split between them; the pipeline then goes on as usual and finds them done. On a
// few cores, J one-thread trainings beat one J-thread training for these small networks
// (docs/perf.md). Each stage's output goes to <run>/<stage>.log.
#include <filesystem>
#include <string>
#include <vector>

#include "train/pipeline/pipeline.h"

namespace ne::train {

// Runs `stages` of the pipeline `po` (whose run directory is `root`); throws ne::Error naming the
// first stage that failed and its log's error line, or that a Ctrl-C stopped them (each stage
// keeps its checkpoint: rerun the command to continue).
void run_stages_in_parallel(const PipelineOptions& po, const std::filesystem::path& root,
                            const std::vector<std::string>& stages, int jobs, int threads);

}  // namespace ne::train
