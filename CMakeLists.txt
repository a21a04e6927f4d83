cmake_minimum_required(VERSION 3.25)
project(noiseerasar VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(NE_BUILD_TESTS "Build the Catch2 test suite" ON)
option(NE_SANITIZE "Build with ASan+UBSan" OFF)
option(NE_USE_PCH "Precompile the LibTorch headers" ON)
option(NE_FUZZ "Build only the torch-free parsers, libFuzzer targets and sanitized unit tests (clang; no LibTorch)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(warnings)
if(NE_FUZZ)
  include(fuzz)  # tests/fuzz: a separate, torch-free build (tools/fuzz.sh, tools/sanitize.sh)
  return()
endif()
include(deps)

# Unity ("jumbo") build: each target's sources compiled in batches of 8 per translation unit, so the
# LibTorch PCH (629 MB, ~8 s of CPU to load) and the shared template instantiations are paid once
# per batch rather than once per file. Cuts a fresh build on 2 cores (the CI machine); an edit then
# recompiles its whole batch, so iterate with -DNE_UNITY=OFF (docs/build.md).
option(NE_UNITY "Compile each target's sources in unity batches (faster fresh builds)" ON)
if(NE_UNITY)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
endif()

# Libraries, one per source folder; layering: common <- {noise, data, models, dist} <- train <- stream <- cli
add_subdirectory(src/common)
add_subdirectory(src/dist)
add_subdirectory(src/noise)
add_subdirectory(src/data)
add_subdirectory(src/models)
add_subdirectory(src/train)
add_subdirectory(src/stream)
add_subdirectory(src/experiments)
add_subdirectory(src/cli)

if(NE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
