# NE_FUZZ=ON: a torch-free build of the file parsers under ASan+UBSan with libFuzzer (clang only),
# used by tools/fuzz.sh and tools/sanitize.sh. LibTorch is neither found nor linked: the parsers'
# sources are compiled straight into ne_fuzz_support (the normal libraries carry the torch PCH).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "NE_FUZZ needs clang (configure with CC=clang CXX=clang++)")
endif()
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(libzip REQUIRED)
find_package(Threads REQUIRED)
find_package(Catch2 2 REQUIRED)

set(_ne_san -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
set(S ${PROJECT_SOURCE_DIR}/src)
file(GLOB _ne_torch_free CONFIGURE_DEPENDS ${S}/common/*.cpp ${S}/noise/*.cpp ${S}/experiments/*.cpp)
add_library(ne_fuzz_support STATIC ${_ne_torch_free}
  ${S}/data/meta.cpp ${S}/data/dataset.cpp ${S}/data/frames.cpp
  ${S}/data/importers/import_common.cpp ${S}/data/importers/ntu_skeleton.cpp ${S}/data/importers/ntu_denoise.cpp
  ${S}/data/importers/npz_reader.cpp ${S}/data/importers/nw_ucla.cpp
  ${S}/data/importers/pose_frames.cpp ${S}/data/importers/kinetics_skeleton.cpp ${S}/data/importers/openpose.cpp
  ${S}/data/importers/pyskl.cpp
  ${S}/data/importers/generic.cpp ${S}/data/importers/generic_skeleton.cpp ${S}/data/kinds.cpp
  ${S}/models/torch_zip_reader.cpp ${S}/models/kinds.cpp ${S}/train/config.cpp ${S}/train/pretrain_config.cpp
  ${S}/stream/frame_parser.cpp ${S}/stream/window_buffer.cpp ${S}/stream/session.cpp)
target_include_directories(ne_fuzz_support PUBLIC ${S})
target_compile_options(ne_fuzz_support PUBLIC ${_ne_san} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(ne_fuzz_support PUBLIC -fsanitize=address,undefined)
target_link_libraries(ne_fuzz_support PUBLIC ne_flags fmt::fmt nlohmann_json::nlohmann_json libzip::zip
                      Threads::Threads)

# One libFuzzer executable per tests/fuzz/fuzz_<name>.cpp; its seeds are tests/fuzz/corpus/<name>.
file(GLOB _ne_fuzz_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_*.cpp)
foreach(src IN LISTS _ne_fuzz_srcs)
  get_filename_component(tgt ${src} NAME_WE)
  add_executable(${tgt} ${src})
  target_link_libraries(${tgt} PRIVATE ne_fuzz_support)
  target_compile_options(${tgt} PRIVATE -fsanitize=fuzzer)
  target_link_options(${tgt} PRIVATE -fsanitize=fuzzer)
endforeach()

# The unit tests that need no LibTorch, under the same sanitizers (tools/sanitize.sh). The
# coverage hooks in ne_fuzz_support resolve to the no-op defaults of the sanitizer runtime.
add_executable(ne_san_tests ${PROJECT_SOURCE_DIR}/tests/catch_main.cpp
  ${PROJECT_SOURCE_DIR}/tests/common/test_npy.cpp
  ${PROJECT_SOURCE_DIR}/tests/import/test_hostile_inputs.cpp
  ${PROJECT_SOURCE_DIR}/tests/noise/test_noise.cpp
  ${PROJECT_SOURCE_DIR}/tests/experiments/test_grid_config.cpp
  ${PROJECT_SOURCE_DIR}/tests/stream/test_frame_parser.cpp ${PROJECT_SOURCE_DIR}/tests/stream/test_window_session.cpp)
target_include_directories(ne_san_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(ne_san_tests PRIVATE NE_BINARY="/nonexistent/noiseerasar"
  NE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/import/data" NE_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(ne_san_tests PRIVATE ne_fuzz_support Catch2::Catch2)
