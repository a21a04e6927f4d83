# ne_noise: label-noise injection (symmetric, asymmetric, instance-dependent) and label files. No torch.
file(GLOB NE_NOISE_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_noise STATIC ${NE_NOISE_SRC})
target_link_libraries(ne_noise PUBLIC ne_common)
