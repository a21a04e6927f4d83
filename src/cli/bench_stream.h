#pragma once
// `noiseerasar bench --stream`: its options and its run (the stream path's latency per window,
// src/stream/stream_bench.h); cmd_bench.cpp adds them and hands over when --stream is given.
#include <cxxopts.hpp>

namespace ne::cli {

void add_stream_bench_options(cxxopts::Options& opts);
int run_stream_bench_command(const cxxopts::ParseResult& r);

}  // namespace ne::cli
