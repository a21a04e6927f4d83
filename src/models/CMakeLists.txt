# ne_models: graphs, CTR-GCN, ST-GCN, HD-GCN, the CM-MoE gate, the model factory, weight I/O.
file(GLOB_RECURSE NE_MODELS_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_models STATIC ${NE_MODELS_SRC} ${PROJECT_SOURCE_DIR}/cmake/pch_anchor.cpp)
target_link_libraries(ne_models PUBLIC ne_common)
ne_use_torch_pch(ne_models)
# Reading PyTorch's zip checkpoints (torch.save) for import-weights.
target_link_libraries(ne_models PUBLIC libzip::zip)
# The topology kernels' slice loop uses OpenMP (libgomp, the runtime LibTorch's CPU build uses);
# only that torch-free file is compiled with it. Without OpenMP the loop runs serially.
find_package(OpenMP COMPONENTS CXX)
if(OpenMP_CXX_FOUND)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/topo_kernels.cpp TARGET_DIRECTORY ne_models
                              PROPERTIES COMPILE_OPTIONS "${OpenMP_CXX_FLAGS}" SKIP_PRECOMPILE_HEADERS ON)
  # the runtime only: OpenMP::OpenMP_CXX would put -fopenmp on every dependent source, which defines
  # _OPENMP and so invalidates the shared torch precompiled header
  target_link_libraries(ne_models PUBLIC ${OpenMP_CXX_LIBRARIES})
endif()
