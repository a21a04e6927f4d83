// noiseerasar bench --backbone NAME [--batch B --frames T --persons M --threads N --device D
// --steps S]: times a backbone (models/bench.h); prints a table, or one JSON object per measurement
// with --json.
#include <torch/torch.h>

#include <iostream>

#include "cli/bench_grad_error.h"
#include "cli/bench_procs.h"
#include "cli/bench_stream.h"
#include "cli/command.h"
#include "cli/model_options.h"
#include "common/allocator.h"
#include "common/error.h"
#include "common/threads.h"
#include "dist/launch_env.h"
#include "dist/world.h"
#include "models/bench.h"
#include "models/sync_norm.h"

namespace ne::cli {
namespace {

void add_bench_options(cxxopts::Options& opts) {
  opts.add_options()("batch", "batch size", cxxopts::value<int>()->default_value("16"))(
      "frames", "window T", cxxopts::value<int>()->default_value("64"))(
      "device", "cpu | cuda", cxxopts::value<std::string>()->default_value("cpu"))(
      "steps", "timed steps per mode", cxxopts::value<int>()->default_value("5"))(
      "warmup", "untimed steps per mode", cxxopts::value<int>()->default_value("2"))(
      "mode", "infer | train | both", cxxopts::value<std::string>()->default_value("both"))(
      "malloc", "glibc allocator: default | tuned (no mmap/trim for large blocks)",
      cxxopts::value<std::string>()->default_value("tuned"))(
      "json", "one JSON object per line per measurement")(
      "precision", "fp32 | bf16 (autocast; fp32 with a warning on a CPU without bf16 instructions) | fp16 (CUDA, "
      "--mode infer); also times a 2048^2 matrix product in it, the reference rate", cxxopts::value<std::string>()->default_value("fp32"))(
      "recompute", "training steps recompute each unit's activations in the backward pass (models/recompute.h): "
      "peak RSS with it; GFLOP/s counts the model's work, not the extra forward")(
      "profile", "write a per-operator trace of the timed steps (chrome://tracing JSON) to this file",
      cxxopts::value<std::string>())(
      "procs", "N >= 2: training throughput of N processes (a Gloo job on 127.0.0.1; --threads and --batch per "
      "process) against 1 process with N x threads and batch N x B", cxxopts::value<int>()->default_value("1"))(
      "sync-bn", "with --procs: synchronised BatchNorm")(
      "no-overlap", "with --procs: average the gradients after backward instead of while it runs")(
      "bucket-cap-mb", "with --procs: gradient all-reduce bucket size in MiB (as train's)",
      cxxopts::value<double>()->default_value("25"));
  add_model_options(opts);
  add_stream_bench_options(opts);
  add_grad_error_options(opts);
  add_common(opts);
}

// --procs N >= 2, the launcher: N copies of this binary, and the 1-process baseline.
int run_procs_launcher(const cxxopts::ParseResult& r, int argc, char** argv, int procs) {
  ProcsBench pb;
  pb.procs = procs;
  pb.threads = r["threads"].as<int>() > 0 ? r["threads"].as<int>() : std::max(1, resolve_threads(0) / procs);
  pb.batch = r["batch"].as<int>();
  pb.sync_bn = r.count("sync-bn") > 0;
  const std::vector<std::string> drop_value = {"--procs", "--threads", "--batch", "--mode"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    bool skip = a == "--json" || a == "--sync-bn";
    for (const auto& d : drop_value) {
      if (a == d) skip = true, ++i;
      if (a.rfind(d + "=", 0) == 0) skip = true;
    }
    if (!skip) pb.args.push_back(a);
  }
  const auto j = run_procs_bench(pb);
  std::cout << (r.count("json") ? j.dump() + "\n" : format_procs_bench(j));
  return 0;
}

// The measurement's options; joins the multi-process job when launched as one of its processes
// (gradients averaged over the job each step).
models::BenchOptions bench_options_from(const cxxopts::ParseResult& r, bool overlap) {
  dist::Options dopt;
  dopt.sync_bn = r.count("sync-bn") > 0;
  dopt.bucket_cap_mb = r["bucket-cap-mb"].as<double>();
  dist::init(dist::read_launch_env(), dopt, r["device"].as<std::string>().rfind("cuda", 0) == 0);
  if (dist::sync_bn()) models::set_norm_reducer([](torch::Tensor& t) { dist::allreduce_sum(t); });
  models::BenchOptions bo;
  if (dist::active())
    bo.backward = [overlap](const torch::Tensor& loss, const std::vector<torch::Tensor>& p) {
      dist::backward_and_average(loss, p, 0, overlap);
    };
  bo.spec = model_spec_from(r);
  bo.batch = r["batch"].as<int>();
  bo.frames = r["frames"].as<int>();
  bo.steps = r["steps"].as<int>();
  bo.warmup = r["warmup"].as<int>();
  bo.mode = r["mode"].as<std::string>();
  bo.device = r["device"].as<std::string>();
  bo.measure_mm = !dist::active();  // a process of a --procs job: its launcher compares
  bo.precision = parse_precision(r["precision"].as<std::string>());
  bo.recompute = r.count("recompute") > 0;
  if (r.count("profile")) bo.profile = r["profile"].as<std::string>();
  return bo;
}

// --json: one object per line per measurement.
void print_bench_json(const models::BenchReport& rep, const models::BenchOptions& bo, const std::string& malloc_mode,
                      bool overlap) {
  const auto& spec = bo.spec;
  for (auto& res : rep.results) {
    nlohmann::json j = {{"backbone", models::backbone_name(spec.backbone)}, {"mode", res.mode},   {"batch", bo.batch},
                        {"frames", bo.frames},          {"persons", spec.persons}, {"threads", rep.threads},
                        {"device", rep.device},    {"samples_per_s", res.samples_per_s},
                        {"ms_per_step", res.ms_per_step}, {"gflops_per_s", res.gflops_per_s},
                        {"peak_rss_mb", res.peak_rss_mb},    {"width", spec.base_channels},
                        {"macs_per_sample", rep.macs_per_sample},   {"malloc", malloc_mode}, {"steps", bo.steps},
                        {"topo", rep.topo}, {"precision", precision_name(rep.precision)}, {"recompute", rep.recompute},
                        {"mm_gflops_per_s", rep.mm_gflops_per_s}, {"mm_fraction", res.mm_fraction}};
    j["peak_cuda_mb"] = nullptr;  // not exposed by this LibTorch build's C++ API
    if (dist::active() && res.mode == "train") {
      const auto [early, buckets] = dist::last_overlap();
      j["overlap"] = overlap ? nlohmann::json{{"buckets_started_during_backward", early}, {"buckets", buckets}}
                             : nlohmann::json("off (--no-overlap)");
    }
    std::cout << j.dump() << std::endl;
  }
}

void print_bench_table(const models::BenchReport& rep, const models::BenchOptions& bo, const std::string& malloc_mode) {
  const auto& spec = bo.spec;
  std::cout << fmt::format(
      "{} width {} | batch {} | T {} | M {} | {} threads | {} | {:.3f} GMAC/sample | malloc {} | topology {} | {} "
      "(mm {:.1f} GFLOP/s){}\n",
      models::backbone_name(spec.backbone), spec.base_channels, bo.batch, bo.frames, spec.persons, rep.threads, rep.device,
      rep.macs_per_sample / 1e9, malloc_mode, rep.topo, precision_name(rep.precision), rep.mm_gflops_per_s,
      rep.recompute ? " | recompute" : "");
  std::cout << fmt::format("{:<6} {:>12} {:>12} {:>10} {:>9} {:>12}\n", "mode", "samples/s", "ms/step", "GFLOP/s", "of mm",
                           "peak RSS MB");
  for (auto& res : rep.results)
    std::cout << fmt::format("{:<6} {:>12.2f} {:>12.1f} {:>10.1f} {:>8.0f}% {:>12.0f}\n", res.mode, res.samples_per_s,
                             res.ms_per_step, res.gflops_per_s, 100 * res.mm_fraction, res.peak_rss_mb);
}

int run_bench(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Benchmark a backbone: inference and training throughput");
  add_bench_options(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  if (r.count("stream")) return run_stream_bench_command(r);
  if (r.count("grad-error")) return run_grad_error_command(r);
  const int procs = r["procs"].as<int>();
  if (procs > 1) return run_procs_launcher(r, argc, argv, procs);
  const bool overlap = r.count("no-overlap") == 0;
  const auto bo = bench_options_from(r, overlap);
  const std::string malloc_mode = r["malloc"].as<std::string>();
  NE_CHECK(malloc_mode == "default" || malloc_mode == "tuned", ConfigError, "--malloc must be default or tuned");
  // tuned: keep freed activation buffers in the heap instead of returning them to the kernel, so
  // the next step does not page-fault them in again
  if (malloc_mode == "tuned") apply_tuned_malloc();
  const auto rep = models::run_bench(bo);
  if (r.count("json"))
    print_bench_json(rep, bo, malloc_mode, overlap);
  else
    print_bench_table(rep, bo, malloc_mode);
  return 0;
}

NE_COMMAND("bench", "time a backbone's inference and training steps (table or --json)", run_bench);

}  // namespace
}  // namespace ne::cli
