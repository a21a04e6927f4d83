# ne_data: dataset format (meta.json + memory-mapped .npy), importers, synthetic generator,
# modalities, augmentation and the batch loader.
file(GLOB_RECURSE NE_DATA_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_data STATIC ${NE_DATA_SRC})
target_link_libraries(ne_data PUBLIC ne_common libzip::zip)
ne_use_torch_pch(ne_data)
