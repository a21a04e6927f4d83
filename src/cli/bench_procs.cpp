#include "cli/bench_procs.h"

#include <cstdio>
#include <filesystem>
#include <random>
#include <sys/wait.h>

#include <fmt/format.h>

#include "common/error.h"
#include "common/log.h"

namespace ne::cli {
namespace {

struct Child {
  FILE* pipe = nullptr;
  std::string cmd, out;
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The training measurement (JSON line, mode "train") of each command, run concurrently.
std::vector<nlohmann::json> run_all(const std::vector<std::string>& cmds) {
  std::vector<Child> kids(cmds.size());
  for (std::size_t i = 0; i < cmds.size(); ++i) {
    kids[i].cmd = cmds[i];
    kids[i].pipe = popen(cmds[i].c_str(), "r");
    NE_CHECK(kids[i].pipe != nullptr, Error, "bench --procs: cannot start {}", cmds[i]);
  }
  std::vector<nlohmann::json> res;
  std::string failed;
  for (auto& k : kids) {
    char buf[4096];
    std::size_t n;
    while ((n = fread(buf, 1, sizeof buf, k.pipe)) > 0) k.out.append(buf, n);
    const int st = pclose(k.pipe);
    const int code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    nlohmann::json found;
    std::size_t pos = 0;
    while (pos < k.out.size()) {
      auto end = k.out.find('\n', pos);
      auto line = k.out.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
      pos = end == std::string::npos ? k.out.size() : end + 1;
      auto j = nlohmann::json::parse(line, nullptr, false);
      if (!j.is_discarded() && j.is_object() && j.value("mode", "") == "train") found = j;
    }
    if (code != 0 || found.is_null()) failed += fmt::format("\n  {} (exit {}): {}", k.cmd, code, k.out);
    res.push_back(found);
  }
  NE_CHECK(failed.empty(), Error, "bench --procs: a measurement failed:{}", failed);
  return res;
}

}  // namespace

nlohmann::json run_procs_bench(const ProcsBench& b) {
  NE_CHECK(b.procs >= 2, ConfigError, "--procs must be >= 2 for a scaling measurement, got {}", b.procs);
  const auto self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::string pass;
  for (const auto& a : b.args) pass += " " + quote(a);
  auto bench_cmd = [&](int threads, int batch) {
    return fmt::format("{} bench{} --mode train --json --threads {} --batch {}{}", quote(self), pass, threads, batch,
                       b.sync_bn ? " --sync-bn" : "");
  };
  // one process, all the threads, the global batch
  NE_LOG_INFO("[bench] 1 process x {} threads, batch {}", b.procs * b.threads, b.procs * b.batch);
  const auto single = run_all({bench_cmd(b.procs * b.threads, b.procs * b.batch) + " 2>&1"}).at(0);
  // N processes: a Gloo job on 127.0.0.1
  std::random_device rd;
  const int port = 30000 + static_cast<int>(rd() % 20000);
  std::vector<std::string> cmds;
  for (int r = 0; r < b.procs; ++r)
    cmds.push_back(fmt::format("RANK={} WORLD_SIZE={} LOCAL_RANK={} MASTER_ADDR=127.0.0.1 MASTER_PORT={} {} 2>&1", r,
                               b.procs, r, port, bench_cmd(b.threads, b.batch)));
  NE_LOG_INFO("[bench] {} processes x {} thread(s), batch {} each (Gloo, 127.0.0.1:{})", b.procs, b.threads, b.batch, port);
  const auto multi = run_all(cmds);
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
