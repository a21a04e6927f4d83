# Catch2 v2 tests under ctest; one executable per source folder (tests/<folder>/*.cpp), tagged
# [unit] / [smoke]. Tests that need ../shared/data skip with a message when it is absent.
include(Catch)
add_library(ne_catch_main OBJECT catch_main.cpp)
target_link_libraries(ne_catch_main PUBLIC Catch2::Catch2)

set(NE_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Real datasets for optional tests")

function(ne_add_test_folder folder)
  # tests/<folder>/**/*.cpp: a folder's tests mirror its sources' subfolders (tests/train/engine, ...)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  set(tgt test_${folder})
  add_executable(${tgt} ${srcs} $<TARGET_OBJECTS:ne_catch_main>)
  target_link_libraries(${tgt} PRIVATE ${ARGN} Catch2::Catch2)
  target_include_directories(${tgt} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # The test code itself at -O1 (after the build type's -O3, so it wins): the work a test does runs
  # in the libraries, built at -O3; the tests' own code compiles 12-25% faster.
  target_compile_options(${tgt} PRIVATE -O1)
  target_compile_definitions(${tgt} PRIVATE
    NE_BINARY="$<TARGET_FILE:noiseerasar>"
    NE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    NE_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools"
    NE_SHARED_DATA="${NE_SHARED_DATA}")
  # One ctest entry per Catch2 case, labelled with its tier tag (ctest -L unit|smoke|e2e):
  #   [unit]  in-process, no binary, seconds     (tools/test.sh --fast: this tier alone)
  #   [smoke] drives the binary on tiny data     [e2e] whole pipelines, resume, multi-process
  # --warn NoTests: a ctest entry that matches no Catch test case fails instead of passing silently
  # (a ';' in a test name used to split it into two entries that ran nothing)
  foreach(tier unit smoke e2e)
    catch_discover_tests(${tgt} TEST_SPEC "[${tier}]" TEST_PREFIX "${folder}: " EXTRA_ARGS --warn NoTests
      PROPERTIES TIMEOUT 900 LABELS ${tier}
      # one intra-op thread per test: ctest runs tests in parallel, and two multi-threaded LibTorch
      # processes on two cores slow each other down ~4x (OpenMP threads spin while they wait)
      ENVIRONMENT NE_THREADS=1)
  endforeach()
endfunction()

ne_add_test_folder(common ne_common)
ne_add_test_folder(noise ne_noise ne_common)
ne_add_test_folder(data ne_data ne_noise ne_common)
ne_add_test_folder(import ne_import ne_data ne_common)
ne_add_test_folder(models ne_models ne_common)
ne_add_test_folder(train ne_train)
ne_add_test_folder(dist ne_train ne_dist)
ne_add_test_folder(cli ne_common)
ne_add_test_folder(stream ne_stream)
ne_add_test_folder(experiments ne_experiments ne_common)
foreach(folder data models train dist stream)
  if(TARGET test_${folder})
    ne_use_torch_pch(test_${folder})
  endif()
endforeach()

# Every Catch2 case carries exactly one tier tag (a case with none would be in no ctest entry).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME "tiers: every test case has one tier tag ([unit], [smoke] or [e2e])"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check_test_tiers.py ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties("tiers: every test case has one tier tag ([unit], [smoke] or [e2e])" PROPERTIES LABELS unit)
endif()

# No function in src/ is over 80 lines, brace to brace (issue 28).
if(Python3_FOUND)
  add_test(NAME "lint: no function in src/ is over 80 lines"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check_function_length.py ${PROJECT_SOURCE_DIR}/src
                   --max 80)
  set_tests_properties("lint: no function in src/ is over 80 lines" PROPERTIES LABELS unit)
endif()

# src/train's libraries are linked one way and its includes follow them (cmake/train_layers.cmake,
# run at every configure); the check itself refuses an include against the order.
add_test(NAME "layers: src/train includes follow the layer order, and one against it is refused"
         COMMAND ${CMAKE_COMMAND} -DNE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/train_layers_fixture
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/train/check_train_layers.cmake)
set_tests_properties("layers: src/train includes follow the layer order, and one against it is refused" PROPERTIES LABELS unit)

# fuzz-replay: each libFuzzer target's entry point over its committed corpus, built with the
# normal compiler (tests/fuzz/replay_main.cpp; no libFuzzer, no sanitizers: tools/sanitize.sh runs
# the sanitized build). A parser that crashes or aborts on a committed input fails here.
file(GLOB _ne_fuzz_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_*.cpp)
foreach(src IN LISTS _ne_fuzz_srcs)
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "fuzz_" "" corpus ${name})
  add_executable(replay_${corpus} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/replay_main.cpp)
  target_link_libraries(replay_${corpus} PRIVATE ne_import ne_experiments ne_stream ne_train)
  target_include_directories(replay_${corpus} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fuzz)
  add_test(NAME "fuzz-replay: ${corpus}" COMMAND replay_${corpus} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${corpus}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties("fuzz-replay: ${corpus}" PROPERTIES LABELS fuzz-replay TIMEOUT 300)
endforeach()

# The example commands of README.md and docs/*.md: subcommands, options and config files exist, and
# the cheap ones (--list-stages, --list, --dump-config, --help) run as written in a fresh folder.
if(Python3_FOUND)
  add_test(NAME "docs: the README's and docs' example commands name real subcommands, options and configs"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check_doc_commands.py $<TARGET_FILE:noiseerasar>
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties("docs: the README's and docs' example commands name real subcommands, options and configs"
                       PROPERTIES LABELS smoke)
endif()
