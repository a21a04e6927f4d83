#include "train/pipeline/parallel_stages.h"

#include <chrono>
#include <csignal>
#include <deque>
#include <map>

#include <fmt/format.h>

#include "common/child_process.h"
#include "common/error.h"
#include "common/fs.h"
#include "common/log.h"
#include "common/signal.h"

namespace ne::train {

void run_stages_in_parallel(const PipelineOptions& po, const std::filesystem::path& root,
                            const std::vector<std::string>& stages, int jobs, int threads) {
  install_interrupt_handler();
  const auto exe = self_executable();
  std::deque<std::string> queue(stages.begin(), stages.end());
  struct Running {
    std::string stage;
    std::chrono::steady_clock::time_point t0;
  };
  std::map<pid_t, Running> running;
  std::vector<std::string> failed;
  bool forwarded = false;
  NE_LOG_INFO("[run] {} training stage(s), {} at once with {} thread(s) each: {}", stages.size(), jobs, threads,
              fmt::format("{}", fmt::join(stages, ", ")));
  while (!queue.empty() || !running.empty()) {
    if (interrupted() && !forwarded) {
      NE_LOG_WARN("[run] interrupted: stopping {} running stage(s) at their next checkpoint", running.size());
      for (auto& [pid, r] : running) ::kill(pid, SIGINT);
      forwarded = true;
      queue.clear();
    }
    while (!forwarded && failed.empty() && static_cast<int>(running.size()) < jobs && !queue.empty()) {
      const auto stage = queue.front();
      queue.pop_front();
      std::vector<std::string> args = {exe.string(), "run", "--config", po.config.string(), "--only-stage", stage,
                                       "--threads", std::to_string(threads)};
      if (!po.out_override.empty()) args.insert(args.end(), {"--out", po.out_override});
      if (po.seed > 0) args.insert(args.end(), {"--seed", std::to_string(po.seed)});
      if (po.fresh) args.push_back("--fresh");
      // the children already share the cores: a pair's second thread each only on request
      args.insert(args.end(), {"--parallel-nets", po.parallel_nets == ParallelNets::on ? "on" : "off"});
      const auto log = root / (stage + ".log");
      const pid_t pid = spawn_logged(args, log, "run: stage " + stage);
      running[pid] = {stage, std::chrono::steady_clock::now()};
      NE_LOG_INFO("[run] stage {}: started in a child process (log {})", stage, log.string());
    }
    const auto ended = poll_child();
    if (!ended) continue;
    if (ended->pid < 0) break;  // no children left
    auto it = running.find(ended->pid);
    if (it == running.end()) continue;
    const auto r = it->second;
    running.erase(it);
    const int code = ended->code;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - r.t0).count();
    if (code == 0) {
      NE_LOG_INFO("[run] stage {}: finished in {:.1f} min", r.stage, s / 60);
      continue;
    }
    const auto log = root / (r.stage + ".log");
    failed.push_back(fmt::format("{} (exit {}): {} (log {})", r.stage, code,
                                 ended->signal ? fmt::format("killed by signal {}", ended->signal) : last_error_line(log),
                                 log.string()));
    if (!forwarded) NE_LOG_WARN("[run] stage {} failed; waiting for the {} running stage(s)", r.stage, running.size());
  }
  NE_CHECK(!forwarded, Error, "interrupted during the parallel training stages: rerun the same command to continue");
  NE_CHECK(failed.empty(), Error, "run --jobs: {} stage(s) failed: {}", failed.size(), fmt::format("{}", fmt::join(failed, "; ")));
}

}  // namespace ne::train
