#pragma once
// Child processes of this binary (`grid` cells, `run --jobs` stages): each in its own process
// group, so a Ctrl-C reaches only the parent, which forwards exactly one SIGINT (a second one
// would make a child exit without its checkpoint); stdout and stderr appended to a log file.
#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ne {

// argv[0] is the program; `env` entries are set (or replaced) in the child's environment. Throws
// ne::Error naming `what` when it cannot start.
pid_t spawn_logged(const std::vector<std::string>& argv, const std::filesystem::path& log, const std::string& what,
                   const std::vector<std::pair<std::string, std::string>>& env = {});
struct ChildExit {
  pid_t pid = -1;  // -1: this process has no children left
  int code = 0;    // exit status, or 128 + the signal that killed it
  int signal = 0;  // that signal, else 0
};
// A child that ended, without blocking for more than ~100 ms; nullopt when none ended meanwhile.
std::optional<ChildExit> poll_child();
// This process's executable for spawning children: /proc/self/exe, the running image (the same
// code as the parent even after a rebuild replaced the file on disk).
std::filesystem::path self_executable();
// The last line of `log` that reads like an error (for a failed child's one-line report).
std::string last_error_line(const std::filesystem::path& log);

}  // namespace ne
