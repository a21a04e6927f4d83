#pragma once
// Helpers shared by the tests: temporary folders and running the noiseerasar binary.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <stdexcept>
#include <random>
#include <sstream>
#include <string>

namespace ne::test {

// A fresh folder under the system temp dir, removed when the object dies.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& tag = "ne") {
    std::random_device rd;
    path = std::filesystem::temp_directory_path() / (tag + "-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::filesystem::path operator/(const std::string& s) const { return path / s; }
};

// Changes the working directory for its lifetime (tests of paths relative to it).
struct InDir {
  std::filesystem::path old;
  explicit InDir(const std::filesystem::path& dir) : old(std::filesystem::current_path()) {
    std::filesystem::current_path(dir);
  }
  ~InDir() {
    std::error_code ec;
    std::filesystem::current_path(old, ec);
  }
  InDir(const InDir&) = delete;
  InDir& operator=(const InDir&) = delete;
};

// A file's bytes ("" when it cannot be opened).
inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Writes bytes to p, creating its folder first.
inline void write_file(const std::filesystem::path& p, const std::string& s) {
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << s;
}

struct RunResult {
  int code = -1;
  std::string output;  // stdout + stderr
};

// Runs a shell command line; returns its exit status (or 128 + signal) and stdout + stderr
// (code -1 when the shell could not be started).
inline RunResult run_shell(const std::string& cmd) {
  RunResult r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) r.output.append(buf, n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  return r;
}

// Runs `noiseerasar <args>` through the shell and captures its output and exit code.
inline RunResult run_cli(const std::string& args) { return run_shell(std::string(NE_BINARY) + " " + args); }

// One folder per test process and tag (created on first use, removed when the process ends).
inline const TempDir& process_dir(const std::string& tag) {
  static std::map<std::string, std::unique_ptr<TempDir>> dirs;
  auto& d = dirs[tag];
  if (!d) d = std::make_unique<TempDir>(tag);
  return *d;
}

// The line of `run --list-stages` output that starts with the stage's name ("(no line for X)" if none).
inline std::string stage_line(const std::string& listing, const std::string& stage) {
  std::istringstream in(listing);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(stage + " ", 0) == 0) return line;
  return "(no line for " + stage + ")";
}

// A synthetic dataset made by `noiseerasar synth ARGS --quiet` once per test process and shared by
// every test case asking with the same ARGS; its folder lives until the process ends.
inline std::string synth_dataset(const std::string& args) {
  static TempDir dir("ne-synth");
  static std::map<std::string, std::string> made;
  auto& path = made[args];
  if (path.empty()) {
    const auto out = dir / ("ds" + std::to_string(made.size()));
    const auto r = run_cli("synth --out " + out.string() + " " + args + " --quiet");
    if (r.code != 0) throw std::runtime_error("synth " + args + " failed: " + r.output);
    path = out.string();
  }
  return path;
}

inline bool shared_data_available(const std::string& sub) {
  return std::filesystem::exists(std::filesystem::path(NE_SHARED_DATA) / sub);
}

}  // namespace ne::test
