# ne_models: graphs, CTR-GCN, ST-GCN, HD-GCN, the CM-MoE gate, the model factory, weight I/O.
file(GLOB_RECURSE NE_MODELS_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_models STATIC ${NE_MODELS_SRC} ${PROJECT_SOURCE_DIR}/cmake/pch_anchor.cpp)
target_link_libraries(ne_models PUBLIC ne_common)
ne_use_torch_pch(ne_models)
# Reading PyTorch's zip checkpoints (torch.save) for import-weights.
target_link_libraries(ne_models PUBLIC libzip::zip)
