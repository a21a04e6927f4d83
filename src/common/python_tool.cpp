#include "common/python_tool.h"

#include <sys/wait.h>

#include <cstdlib>

namespace ne {
namespace {

std::string quote(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

int status_of(int rc) { return rc == -1 ? -1 : (WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc)); }

}  // namespace

std::string find_python_with(const std::string& module) {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("NE_PYTHON"); env && *env) candidates.emplace_back(env);
  candidates.emplace_back("python3");
  candidates.emplace_back("/usr/bin/python3");
  for (const auto& py : candidates) {
    const std::string cmd = quote(py) + " -c " + quote("import " + module) + " >/dev/null 2>&1";
    if (status_of(std::system(cmd.c_str())) == 0) return py;
  }
  return "";
}

std::filesystem::path tool_script(const std::string& name, const std::string& compiled_tools_dir) {
  const char* env = std::getenv("NE_TOOLS_DIR");
  return std::filesystem::path(env && *env ? env : compiled_tools_dir) / name;
}

int run_python_script(const std::string& python, const std::filesystem::path& script, const std::vector<std::string>& args) {
  std::string cmd = quote(python) + " " + quote(script.string());
  for (const auto& a : args) cmd += " " + quote(a);
  return status_of(std::system(cmd.c_str()));
}

}  // namespace ne
