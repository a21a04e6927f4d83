#include "cli/bench_procs.h"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>

#include <fmt/format.h>

#include "common/child_process.h"
#include "common/error.h"
#include "common/job_pool.h"
#include "common/log.h"

namespace ne::cli {
namespace {

// The training measurement (JSON line, mode "train") of each job, run all at once (the ranks of
// one job must start together); their output goes to log files in a fresh temporary folder.
std::vector<nlohmann::json> run_all(std::vector<Job> jobs) {
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("noiseerasar-bench-procs-{}", ::getpid());
  std::filesystem::create_directories(dir);
  for (std::size_t i = 0; i < jobs.size(); ++i) jobs[i].log = dir / fmt::format("job{}.log", i);
  const auto ended = run_jobs(jobs, static_cast<int>(jobs.size()), /*stop_on_failure=*/false);
  std::vector<nlohmann::json> res;
  std::string failed;
  for (const auto& j : jobs) {
    std::ifstream f(j.log);
    std::string line, out;
    nlohmann::json found;
    while (std::getline(f, line)) {
      out += line + "\n";
      auto js = nlohmann::json::parse(line, nullptr, false);
      if (!js.is_discarded() && js.is_object() && js.value("mode", "") == "train") found = js;
    }
    const auto e = std::find_if(ended.begin(), ended.end(), [&](const JobEnd& x) { return x.name == j.name; });
    const int code = e == ended.end() ? -1 : e->code;
    if (code != 0 || found.is_null()) failed += fmt::format("\n  {} (exit {}): {}", j.name, code, out);
    res.push_back(found);
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  NE_CHECK(failed.empty(), Error, "bench --procs: a measurement failed:{}", failed);
  return res;
}

}  // namespace

nlohmann::json run_procs_bench(const ProcsBench& b) {
  NE_CHECK(b.procs >= 2, ConfigError, "--procs must be >= 2 for a scaling measurement, got {}", b.procs);
  const auto self = self_executable().string();
  auto bench_job = [&](const std::string& name, int threads, int batch) {
    Job j;
    j.name = name;
    j.argv = {self, "bench"};
    j.argv.insert(j.argv.end(), b.args.begin(), b.args.end());
    for (const auto& a : {std::string("--mode"), std::string("train"), std::string("--json"), std::string("--threads"),
                          std::to_string(threads), std::string("--batch"), std::to_string(batch)})
      j.argv.push_back(a);
    if (b.sync_bn) j.argv.push_back("--sync-bn");
    return j;
  };
  // one process, all the threads, the global batch
  NE_LOG_INFO("[bench] 1 process x {} threads, batch {}", b.procs * b.threads, b.procs * b.batch);
  const auto single = run_all({bench_job("bench: 1 process", b.procs * b.threads, b.procs * b.batch)}).at(0);
  // N processes: a Gloo job on 127.0.0.1
  std::random_device rd;
  const int port = 30000 + static_cast<int>(rd() % 20000);
  std::vector<Job> jobs;
  for (int r = 0; r < b.procs; ++r) {
    jobs.push_back(bench_job(fmt::format("bench: rank {}", r), b.threads, b.batch));
    jobs.back().env = {{"RANK", std::to_string(r)}, {"WORLD_SIZE", std::to_string(b.procs)}, {"LOCAL_RANK", std::to_string(r)},
                       {"MASTER_ADDR", "127.0.0.1"}, {"MASTER_PORT", std::to_string(port)}};
  }
  NE_LOG_INFO("[bench] {} processes x {} thread(s), batch {} each (Gloo, 127.0.0.1:{})", b.procs, b.threads, b.batch, port);
  const auto multi = run_all(jobs);
  double total = 0, slowest_ms = 0;
  for (const auto& m : multi) {
    slowest_ms = std::max(slowest_ms, m["ms_per_step"].get<double>());
    total += m["samples_per_s"].get<double>();
  }
  // every process steps in lockstep (the all-reduce waits for the slowest): the job's rate is the
  // global batch over the slowest process's step time
  const double job = b.procs * b.batch / (slowest_ms / 1000.0);
  const double one = single["samples_per_s"].get<double>();
  return {{"procs", b.procs},
          {"threads_per_proc", b.threads},
          {"batch_per_proc", b.batch},
          {"single", {{"threads", b.procs * b.threads}, {"batch", b.procs * b.batch}, {"samples_per_s", one},
                      {"ms_per_step", single["ms_per_step"]}}},
          {"multi", {{"samples_per_s", job}, {"ms_per_step", slowest_ms}, {"per_rank", multi}, {"sum_of_ranks", total}}},
          {"scaling", job / one},
          {"backbone", single["backbone"]},
          {"width", single["width"]},
          {"frames", single["frames"]},
          {"sync_bn", b.sync_bn}};
}

std::string format_procs_bench(const nlohmann::json& j) {
  std::string s = fmt::format("{} width {} | T {} | global batch {} | training steps{}\n", j["backbone"].get<std::string>(),
                              j["width"].get<int>(), j["frames"].get<int>(), j["single"]["batch"].get<int>(),
                              j["sync_bn"].get<bool>() ? " | sync-bn" : "");
  s += fmt::format("{:<34} {:>12} {:>10} {:>8}\n", "setup", "samples/s", "ms/step", "ratio");
  s += fmt::format("{:<34} {:>12.2f} {:>10.1f} {:>8.2f}\n",
                   fmt::format("1 process x {} threads, batch {}", j["single"]["threads"].get<int>(), j["single"]["batch"].get<int>()),
                   j["single"]["samples_per_s"].get<double>(), j["single"]["ms_per_step"].get<double>(), 1.0);
  s += fmt::format("{:<34} {:>12.2f} {:>10.1f} {:>8.2f}\n",
                   fmt::format("{} processes x {} thread(s), batch {}", j["procs"].get<int>(), j["threads_per_proc"].get<int>(),
                               j["batch_per_proc"].get<int>()),
                   j["multi"]["samples_per_s"].get<double>(), j["multi"]["ms_per_step"].get<double>(), j["scaling"].get<double>());
  return s;
}

}  // namespace ne::cli
