#include "common/child_process.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <thread>

#include <csignal>
#include <cstring>
#include <fstream>

#include "common/error.h"

extern char** environ;

namespace ne {

pid_t spawn_logged(const std::vector<std::string>& args, const std::filesystem::path& log, const std::string& what,
                   const std::vector<std::pair<std::string, std::string>>& env) {
  NE_CHECK(!args.empty(), Error, "{}: nothing to start", what);
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  const std::string log_s = log.string();
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_s.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setpgroup(&attr, 0);
  sigset_t def;
  sigemptyset(&def);
  sigaddset(&def, SIGINT);
  sigaddset(&def, SIGTERM);
  posix_spawnattr_setsigdefault(&attr, &def);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGDEF);
  // the environment: this process's, with `env`'s names replaced
  std::vector<std::string> envs;
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    bool replaced = false;
    for (const auto& [k, v] : env) replaced = replaced || kv.compare(0, k.size() + 1, k + "=") == 0;
    if (!replaced) envs.push_back(kv);
  }
  for (const auto& [k, v] : env) envs.push_back(k + "=" + v);
  std::vector<char*> envp;
  for (auto& s : envs) envp.push_back(s.data());
  envp.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, &attr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  NE_CHECK(rc == 0, Error, "{}: could not start {}: {}", what, args[0], std::strerror(rc));
  return pid;
}

std::optional<ChildExit> poll_child() {
  int wst = 0;
  const pid_t pid = ::waitpid(-1, &wst, WNOHANG);
  if (pid == 0 || (pid < 0 && errno == EINTR)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    return std::nullopt;
  }
  ChildExit e;
  if (pid < 0) return e;
  e.pid = pid;
  e.signal = WIFSIGNALED(wst) ? WTERMSIG(wst) : 0;
  e.code = WIFEXITED(wst) ? WEXITSTATUS(wst) : 128 + e.signal;
  return e;
}

std::filesystem::path self_executable() {
  // The running image itself, not the file its path names now: a rebuild replaces the binary while
  // a long run is in flight (its path then reads "... (deleted)" and the new file is other code),
  // and every child must run the parent's code. exec of /proc/self/exe starts that image.
  std::error_code ec;
  const auto image = std::filesystem::read_symlink("/proc/self/exe", ec);
  NE_CHECK(!ec && !image.empty(), Error, "cannot find this program's executable (/proc/self/exe): {}", ec.message());
  return "/proc/self/exe";
}

std::string last_error_line(const std::filesystem::path& log) {
  std::ifstream f(log);
  std::string line, last, last_error;
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    last = line;
    if (line.find("error") != std::string::npos || line.find("Error") != std::string::npos) last_error = line;
  }
  std::string s = last_error.empty() ? last : last_error;
  if (s.size() > 400) s = s.substr(0, 400) + "...";
  return s;
}

}  // namespace ne
