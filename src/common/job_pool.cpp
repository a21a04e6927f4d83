#include "common/job_pool.h"

#include <csignal>
#include <deque>

#include <fmt/format.h>

#include "common/child_process.h"
#include "common/error.h"
#include "common/log.h"
#include "common/signal.h"

namespace ne {

std::string JobEnd::describe() const {
  return fmt::format("exit {}: {} (log {})", code, signal ? fmt::format("killed by signal {}", signal) : last_error_line(log),
                     log.string());
}

JobPool::JobPool() { install_interrupt_handler(); }

pid_t JobPool::start(const Job& j) {
  const pid_t pid = spawn_logged(j.argv, j.log, j.name, j.env);
  running_[pid] = {j, std::chrono::steady_clock::now()};
  return pid;
}

bool JobPool::interrupted() {
  if (ne::interrupted() && !forwarded_) {
    if (!running_.empty())
      NE_LOG_WARN("interrupted: stopping {} running job(s) at their next checkpoint", running_.size());
    for (auto& [pid, r] : running_) ::kill(pid, SIGINT);
    forwarded_ = true;
  }
  return forwarded_;
}

std::optional<JobEnd> JobPool::wait_one() {
  while (!running_.empty()) {
    interrupted();
    const auto ended = poll_child();
    if (!ended) continue;
    if (ended->pid < 0) break;  // no children left
    auto it = running_.find(ended->pid);
    if (it == running_.end()) continue;  // not ours
    JobEnd e;
    e.name = it->second.job.name;
    e.pid = ended->pid;
    e.code = ended->code;
    e.signal = ended->signal;
    e.log = it->second.job.log;
    e.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.t0).count();
    running_.erase(it);
    return e;
  }
  return std::nullopt;
}

std::vector<JobEnd> run_jobs(const std::vector<Job>& jobs, int slots, bool stop_on_failure,
                             const std::function<void(const Job&, pid_t)>& on_start,
                             const std::function<void(const JobEnd&)>& on_end) {
  JobPool pool;
  std::deque<const Job*> queue;
  for (const auto& j : jobs) queue.push_back(&j);
  std::vector<JobEnd> ended;
  bool failed = false;
  for (;;) {
    while (!pool.interrupted() && !(stop_on_failure && failed) && static_cast<int>(pool.running()) < slots &&
           !queue.empty()) {
      const Job& j = *queue.front();
      queue.pop_front();
      const pid_t pid = pool.start(j);
      if (on_start) on_start(j, pid);
    }
    auto e = pool.wait_one();
    if (!e) break;
    failed = failed || !e->ok();
    if (on_end) on_end(*e);
    ended.push_back(std::move(*e));
  }
  return ended;
}

}  // namespace ne
