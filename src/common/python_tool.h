#pragma once
// Calling the plotting scripts in tools/ (matplotlib): finding a python3 that has the module, and
// running a script with arguments. Drawing is optional everywhere: callers say what is missing.
#include <filesystem>
#include <string>
#include <vector>

namespace ne {

// The first of $NE_PYTHON, python3 (PATH), /usr/bin/python3 that can `import <module>`; "" if none.
std::string find_python_with(const std::string& module);
// tools/<name>: $NE_TOOLS_DIR/<name> when set, else <compiled_tools_dir>/<name>.
std::filesystem::path tool_script(const std::string& name, const std::string& compiled_tools_dir);
// Runs `python script args...` (each argument shell-quoted); returns the exit status (-1: not run).
int run_python_script(const std::string& python, const std::filesystem::path& script, const std::vector<std::string>& args);

}  // namespace ne
