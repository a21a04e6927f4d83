#pragma once
// The one runner of this binary's child processes: `run --jobs` stages, `grid` cells and
// `bench --procs` ranks. Each job is a process of its own group (common/child_process.h) whose
// stdout and stderr go to a log file; a Ctrl-C reaches only this process, which forwards exactly
// one SIGINT to every running job and starts no more (a second one would make a child exit
// without its checkpoint).
#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ne {

struct Job {
  std::string name;                                      // for messages
  std::vector<std::string> argv;                         // argv[0]: the program
  std::filesystem::path log;                             // stdout + stderr, appended
  std::vector<std::pair<std::string, std::string>> env;  // set (or replaced) in the child's environment
};

struct JobEnd {
  std::string name;
  pid_t pid = -1;
  int code = 0;    // exit status, or 128 + the signal that killed it
  int signal = 0;  // that signal, else 0
  double wall_s = 0;
  std::filesystem::path log;
  bool ok() const { return code == 0; }
  // One line for an error message: the exit and the log's last error-like line.
  std::string describe() const;
};

class JobPool {
 public:
  // Installs the interrupt handler (common/signal.h).
  JobPool();
  // Starts `j` now; returns its pid. Throws ne::Error naming the job when it cannot start.
  pid_t start(const Job& j);
  // Blocks until a running job ends (forwarding an interrupt meanwhile); nullopt when none runs.
  std::optional<JobEnd> wait_one();
  std::size_t running() const { return running_.size(); }
  // Whether a Ctrl-C was forwarded to the jobs (the caller then starts none).
  bool interrupted();

 private:
  struct Running {
    Job job;
    std::chrono::steady_clock::time_point t0;
  };
  std::map<pid_t, Running> running_;
  bool forwarded_ = false;
};

// Runs `jobs` at most `slots` at a time, in order; `on_start` / `on_end` (either may be empty)
// see each one. Stops starting jobs once one failed when `stop_on_failure`, or on an interrupt;
// returns every ended job in the order they ended.
std::vector<JobEnd> run_jobs(const std::vector<Job>& jobs, int slots, bool stop_on_failure,
                             const std::function<void(const Job&, pid_t)>& on_start = {},
                             const std::function<void(const JobEnd&)>& on_end = {});

}  // namespace ne
