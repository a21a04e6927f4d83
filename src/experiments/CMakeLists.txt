# ne_experiments: benchmark grids (child `run` processes, per-cell status) and reports (the paper's
# tables and figure data from run folders). No torch: these files compile in seconds.
file(GLOB NE_EXPERIMENTS_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_experiments STATIC ${NE_EXPERIMENTS_SRC})
target_link_libraries(ne_experiments PUBLIC ne_common)
