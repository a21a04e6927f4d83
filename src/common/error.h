#pragma once
// Error types. Library code throws; only main() catches, prints one line and picks the exit code.
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace ne {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// Bad command line or configuration (exit code 2).
struct ConfigError : Error {
  using Error::Error;
};
// Bad or missing input data: the message names the file and what was wrong.
struct DataError : Error {
  using Error::Error;
};
// Checkpoint version, key or shape mismatch.
struct CheckpointError : Error {
  using Error::Error;
};

}  // namespace ne

#define NE_CHECK(cond, ErrorType, ...)                       \
  do {                                                       \
    if (!(cond)) throw ErrorType(fmt::format(__VA_ARGS__));  \
  } while (0)
