# Catch2 v2 tests under ctest; one executable per source folder (tests/<folder>/*.cpp), tagged
# [unit] / [smoke]. Tests that need ../shared/data skip with a message when it is absent.
include(Catch)
add_library(ne_catch_main OBJECT catch_main.cpp)
target_link_libraries(ne_catch_main PUBLIC Catch2::Catch2)

set(NE_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Real datasets for optional tests")

function(ne_add_test_folder folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  set(tgt test_${folder})
  add_executable(${tgt} ${srcs} $<TARGET_OBJECTS:ne_catch_main>)
  target_link_libraries(${tgt} PRIVATE ${ARGN} Catch2::Catch2)
  target_include_directories(${tgt} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${tgt} PRIVATE
    NE_BINARY="$<TARGET_FILE:noiseerasar>"
    NE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    NE_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools"
    NE_SHARED_DATA="${NE_SHARED_DATA}")
  # --warn NoTests: a ctest entry that matches no Catch test case fails instead of passing silently
  # (a ';' in a test name used to split it into two entries that ran nothing)
  catch_discover_tests(${tgt} TEST_PREFIX "${folder}: " EXTRA_ARGS --warn NoTests PROPERTIES TIMEOUT 900
    # one intra-op thread per test: ctest runs tests in parallel, and two multi-threaded LibTorch
    # processes on two cores slow each other down ~4x (OpenMP threads spin while they wait)
    ENVIRONMENT NE_THREADS=1)
endfunction()

ne_add_test_folder(common ne_common)
ne_add_test_folder(noise ne_noise ne_common)
ne_add_test_folder(data ne_data ne_noise ne_common)
ne_add_test_folder(import ne_import ne_data ne_common)
ne_add_test_folder(models ne_models ne_common)
ne_add_test_folder(train ne_train)
ne_add_test_folder(dist ne_train ne_dist)
ne_add_test_folder(cli ne_common)
ne_add_test_folder(experiments ne_experiments ne_common)
foreach(folder data models train dist)
  if(TARGET test_${folder})
    ne_use_torch_pch(test_${folder})
  endif()
endforeach()
