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

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(warnings)
include(deps)

# Libraries, one per source folder; layering: common <- {noise, data, models} <- train <- cli
add_subdirectory(src/common)
add_subdirectory(src/noise)
add_subdirectory(src/data)
add_subdirectory(src/models)
add_subdirectory(src/train)
add_subdirectory(src/experiments)
add_subdirectory(src/cli)

if(NE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
