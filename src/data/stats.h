#pragma once
// Human-readable dataset summary (the `info` subcommand).
#include <string>

#include "data/dataset.h"

namespace ne::data {

// Classes, samples per class and split, frame statistics, joints, persons. With `scan`, also
// reads every sample: checks for NaN/Inf and counts samples per number of present persons.
// With a label name, adds the noisy-label agreement per split.
std::string format_summary(const Dataset& ds, bool scan, const std::string& label_name = "");

}  // namespace ne::data
