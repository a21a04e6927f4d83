# ne_data: dataset format (meta.json + memory-mapped .npy), importers, synthetic generator,
# modalities, augmentation and the batch loader.
file(GLOB NE_DATA_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_data STATIC ${NE_DATA_SRC})
target_link_libraries(ne_data PUBLIC ne_common)
ne_use_torch_pch(ne_data)

# ne_import: the `prepare` importers (NTU raw skeletons, CTR-GCN npz, NW-UCLA, generic). No torch.
file(GLOB NE_IMPORT_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/importers/*.cpp)
add_library(ne_import STATIC ${NE_IMPORT_SRC} ${PROJECT_SOURCE_DIR}/cmake/pch_anchor.cpp)
target_link_libraries(ne_import PUBLIC ne_data ne_common libzip::zip)
