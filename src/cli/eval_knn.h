#pragma once
// eval --knn: the label-free quality readout of a checkpoint's embedding (cmd_eval.cpp).
#include <cxxopts.hpp>

#include "train/config.h"

namespace ne::cli {

void add_knn_eval_flags(cxxopts::Options& opts);
// kNN top-1 of the checkpoint's pooled embedding (--ckpt: encoder.pt or any classifier checkpoint)
// on the test split against the training split's given and true labels; --agreement-out FILE also
// writes each training sample's kNN label agreement (knn_agreement.npy) and prints the kNN
// noise-rate estimate; --eval-out DIR writes knn.json.
int run_knn_eval(const cxxopts::ParseResult& r, train::TrainConfig cfg);

}  // namespace ne::cli
