#pragma once
// Shared by the libFuzzer targets (tests/fuzz/fuzz_<name>.cpp, built with -DNE_FUZZ=ON): a
// per-process scratch folder and writing an input to a file there, for parsers that take a path.
// A target catches ne::Error only: any other exception escaping a parser is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

namespace ne::fuzz {

// <tmp>/ne-fuzz-<pid>, created once and removed at exit.
inline const std::filesystem::path& scratch() {
  struct Dir {
    std::filesystem::path p;
    Dir() {
      p = std::filesystem::temp_directory_path() / ("ne-fuzz-" + std::to_string(::getpid()));
      std::filesystem::create_directories(p);
    }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(p, ec);
    }
  };
  static Dir d;
  return d.p;
}

inline void write_file(const std::filesystem::path& p, const std::uint8_t* data, std::size_t size) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

// Folds bytes into a value the optimiser cannot drop, so every byte a parser hands out is read
// (ASan then reports a row pointer past the mapping).
inline volatile std::uint8_t sink = 0;
inline void touch(const void* p, std::size_t n) {
  const auto* b = static_cast<const std::uint8_t*>(p);
  std::uint8_t x = 0;
  for (std::size_t i = 0; i < n; ++i) x ^= b[i];
  sink = sink ^ x;
}

// An expected rejection (ne::Error); printed with NE_FUZZ_VERBOSE=1, to check what seeds reach.
inline void rejected(const std::exception& e) {
  static const bool verbose = std::getenv("NE_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "rejected: %s\n", e.what());
}

}  // namespace ne::fuzz
