#pragma once
// Shared by the pose importers' tests (test_kinetics_skeleton.cpp, test_openpose.cpp): writing a
// fixture file and catching the DataError an import must throw.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/error.h"

namespace ne::test {

inline void write_text(const std::filesystem::path& p, const std::string& s) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << s;
}

// The message of the DataError fn throws (the test fails when it throws none).
template <class Fn>
std::string data_error(Fn&& fn) {
  try {
    fn();
  } catch (const DataError& e) {
    return e.what();
  }
  FAIL("no DataError");
  return "";
}

}  // namespace ne::test
