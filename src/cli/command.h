#pragma once
// The subcommand table. A subcommand is one cmd_<name>.cpp that defines a run function and
// registers it with NE_COMMAND(name, summary, fn). main() only dispatches.
#include <functional>
#include <string>
#include <vector>

#include <cxxopts.hpp>

namespace ne::cli {

using CommandFn = std::function<int(int argc, char** argv)>;

struct Command {
  std::string name;
  std::string summary;
  CommandFn run;
};

std::vector<Command>& commands();
struct Registrar {
  Registrar(std::string name, std::string summary, CommandFn fn);
};

// Parses argv with cxxopts. Prints help and returns false on --help; throws ConfigError naming the
// bad option and listing the valid ones on an unknown or malformed option, or on a stray argument.
bool parse(cxxopts::Options& opts, int argc, char** argv, cxxopts::ParseResult& out);
// Adds the options every subcommand shares (--help, --threads, --quiet, --verbose).
void add_common(cxxopts::Options& opts);
// Applies the shared options: thread count (LibTorch starts with 1 intra-op thread), log level.
void apply_common(const cxxopts::ParseResult& r);

}  // namespace ne::cli

#define NE_CONCAT_INNER(a, b) a##b
#define NE_CONCAT(a, b) NE_CONCAT_INNER(a, b)
// __COUNTER__, not __LINE__: two commands of one unity batch may sit on the same line of their files
#define NE_COMMAND(name, summary, fn) static ::ne::cli::Registrar NE_CONCAT(ne_cmd_, __COUNTER__)(name, summary, fn)
