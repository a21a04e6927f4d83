#pragma once
// `noiseerasar bench --stream`: the latency of one window through the whole stream path (the JSON
// frame that completes a hop parsed, the window's evaluation view, the model, the output line),
// as `stream` reports it in latency_ms, over random frames.
#include <string>

#include <nlohmann/json.hpp>

#include "stream/predictor.h"
#include "stream/window_buffer.h"

namespace ne::stream {

struct StreamBenchOptions {
  WindowPlan plan;
  int windows = 100;  // timed
  int warmup = 5;     // untimed, first
};

struct StreamBenchResult {
  int windows = 0;
  double p50_ms = 0, p99_ms = 0, mean_ms = 0, max_ms = 0, windows_per_s = 0;
  nlohmann::json to_json() const;
};

StreamBenchResult run_stream_bench(StreamPredictor& p, const StreamBenchOptions& o);
// The q-quantile (0..1) of `ms` by the nearest-rank rule (sorted copy); 0 when empty.
double quantile_ms(std::vector<double> ms, double q);

}  // namespace ne::stream
