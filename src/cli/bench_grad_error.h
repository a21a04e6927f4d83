#pragma once
// `noiseerasar bench --grad-error CKPT --input X.npy --labels Y.npy [--precision bf16] [--json]`:
// the gradients of one training step in a lower precision against fp32 (models/grad_error.h);
// cmd_bench.cpp adds the options and hands over when --grad-error is given.
#include <cxxopts.hpp>

namespace ne::cli {

void add_grad_error_options(cxxopts::Options& opts);
int run_grad_error_command(const cxxopts::ParseResult& r);

}  // namespace ne::cli
