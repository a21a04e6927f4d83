#include "cli/command.h"

#include <torch/torch.h>

#include <iostream>

#include "common/error.h"
#include "common/log.h"
#include "common/threads.h"

namespace ne::cli {

std::vector<Command>& commands() {
  static std::vector<Command> table;
  return table;
}

Registrar::Registrar(std::string name, std::string summary, CommandFn fn) {
  commands().push_back({std::move(name), std::move(summary), std::move(fn)});
}

void add_common(cxxopts::Options& opts) {
  opts.add_options("common")("h,help", "show this help")(
      "threads", "intra-op threads (0 = $NE_THREADS, else $OMP_NUM_THREADS, else all cores)", cxxopts::value<int>()->default_value("0"))(
      "q,quiet", "only errors and warnings")("v,verbose", "debug output");
}

void apply_common(const cxxopts::ParseResult& r) {
  if (r.count("quiet")) log::set_level(log::Level::quiet);
  if (r.count("verbose")) log::set_level(log::Level::debug);
  int t = r["threads"].as<int>();
  NE_CHECK(t >= 0, ConfigError, "--threads must be >= 0, got {}", t);
  torch::set_num_threads(resolve_threads(t));
}

bool parse(cxxopts::Options& opts, int argc, char** argv, cxxopts::ParseResult& out) {
  try {
    out = opts.parse(argc, argv);
  } catch (const cxxopts::exceptions::exception& e) {
    std::string valid;
    for (const auto& g : opts.groups())
      for (const auto& o : opts.group_help(g).options) valid += (valid.empty() ? "--" : ", --") + o.l.front();
    throw ConfigError(fmt::format("{} (valid options: {})", e.what(), valid));
  }
  if (out.count("help")) {
    std::cout << opts.help() << std::endl;
    return false;
  }
  if (!out.unmatched().empty())
    throw ConfigError(fmt::format("unexpected argument '{}'", out.unmatched().front()));
  apply_common(out);
  return true;
}

}  // namespace ne::cli
