// noiseerasar <subcommand> [options]: dispatch only. Exit codes: 0 ok, 1 runtime error,
// 2 usage/config error.
#include <torch/torch.h>

#include <algorithm>
#include <iostream>

#include "cli/command.h"
#include "common/allocator.h"
#include "common/error.h"

namespace {
void usage() {
  auto cmds = ne::cli::commands();
  std::sort(cmds.begin(), cmds.end(), [](auto& a, auto& b) { return a.name < b.name; });
  std::cout << "noiseerasar: skeleton action recognition with noisy labels (NoiseEraSAR)\n\n"
               "usage: noiseerasar <subcommand> [options]   (noiseerasar <subcommand> --help)\n\nsubcommands:\n";
  for (const auto& c : cmds) std::cout << "  " << c.name << std::string(16 - std::min<size_t>(15, c.name.size()), ' ') << c.summary << "\n";
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h" || std::string(argv[1]) == "help") {
    usage();
    return argc < 2 ? 2 : 0;
  }
  const std::string name = argv[1];
  if (name != "bench") ne::tune_allocator();  // bench sets the allocator itself (--malloc)
  for (const auto& c : ne::cli::commands()) {
    if (c.name != name) continue;
    std::string prog = "noiseerasar " + name;
    argv[1] = prog.data();
    try {
      return c.run(argc - 1, argv + 1);
    } catch (const ne::ConfigError& e) {
      std::cerr << "noiseerasar " << name << ": error: " << e.what() << "\n";
      return 2;
    } catch (const c10::Error& e) {
      std::cerr << "noiseerasar " << name << ": error: " << e.what_without_backtrace() << "\n";
      return 1;
    } catch (const std::exception& e) {
      std::cerr << "noiseerasar " << name << ": error: " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << "noiseerasar: unknown subcommand '" << name << "' (run `noiseerasar --help` for the list)\n";
  return 2;
}
