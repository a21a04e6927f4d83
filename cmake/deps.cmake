# Third-party dependencies: all from Debian packages (tools/install-deps.sh), or a newer LibTorch
# given through -DCMAKE_PREFIX_PATH=/path/to/libtorch (e.g. a CUDA build).
find_package(Torch REQUIRED)
find_package(cxxopts REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(libzip REQUIRED)
find_package(Threads REQUIRED)
if(NE_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
endif()

# ne_torch: LibTorch plus its required flags. Torch's imported target carries the ABI define.
add_library(ne_torch INTERFACE)
target_link_libraries(ne_torch INTERFACE ${TORCH_LIBRARIES})
separate_arguments(_ne_torch_flags UNIX_COMMAND "${TORCH_CXX_FLAGS}")
target_compile_options(ne_torch INTERFACE ${_ne_torch_flags})

# One precompiled header for <torch/torch.h>, built once and reused by every torch target
# (a translation unit including torch/torch.h takes ~40 s to compile on 2 cores otherwise).
add_library(ne_torch_pch STATIC ${CMAKE_CURRENT_LIST_DIR}/pch_anchor.cpp)
target_link_libraries(ne_torch_pch PUBLIC ne_torch ne_flags fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
if(NE_USE_PCH)
  target_precompile_headers(ne_torch_pch PRIVATE <torch/torch.h> <fmt/format.h> <nlohmann/json.hpp>
                            <vector> <string> <memory>)
endif()

# ne_use_torch_pch(target): link torch and reuse the shared precompiled header in the sources
# that include torch (loading the PCH costs ~10 s, so plain C++ sources skip it).
function(ne_use_torch_pch tgt)
  target_link_libraries(${tgt} PUBLIC ne_torch)
  if(NE_USE_PCH)
    target_precompile_headers(${tgt} REUSE_FROM ne_torch_pch)
    get_target_property(srcs ${tgt} SOURCES)
    foreach(src IN LISTS srcs)
      if(src MATCHES "\\.cpp$" AND EXISTS "${src}")
        file(STRINGS "${src}" torch_lines REGEX "#include [<\"](torch/|ATen/|c10/|models/|train/|data/(features|augment|loader|batch))")
        if(NOT torch_lines)
          # compiled alone, without the PCH (a unity batch carries the PCH of its torch sources)
          set_source_files_properties(${src} TARGET_DIRECTORY ${tgt} PROPERTIES SKIP_PRECOMPILE_HEADERS ON
                                      SKIP_UNITY_BUILD_INCLUSION ON)
        endif()
      endif()
    endforeach()
  endif()
endfunction()
