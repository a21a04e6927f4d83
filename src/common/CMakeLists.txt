# ne_common: errors, logging, atomic file output, .npy I/O with memory mapping, JSON helpers. No torch.
file(GLOB NE_COMMON_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_common STATIC ${NE_COMMON_SRC})
target_include_directories(ne_common PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(ne_common PUBLIC ne_flags fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
