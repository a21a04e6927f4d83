#pragma once
// What a run takes from the process it runs in (the context of a Trainer's run; the pipeline's
// graph has its own RunContext, pipeline/stage_node.h), passed to what needs it (the Trainer, its
// observers through TrainContext) instead of read from process-wide state: how the processes
// work together (parallel.h: one process, or the c10d job) and so which process writes.
#include <memory>

#include "train/engine/parallel.h"

namespace ne::train {

struct ProcessContext {
  std::shared_ptr<Parallel> parallel;  // never null once made by the functions below

  bool writes() const { return parallel->writes(); }
  // One process (whatever the process joined): what tests use.
  static ProcessContext single_process() { return {std::make_shared<SingleProcess>()}; }
  // The job this process joined with dist::init, else one process.
  static ProcessContext of_process() { return {process_parallel()}; }
};

}  // namespace ne::train
