# The noiseerasar binary: one small cmd_*.cpp per subcommand, registered in a command table.
file(GLOB NE_CLI_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(noiseerasar ${NE_CLI_SRC})
target_link_libraries(noiseerasar PRIVATE ne_experiments ne_stream ne_train ne_import ne_data ne_models ne_noise ne_common cxxopts::cxxopts)
ne_use_torch_pch(noiseerasar)
set_target_properties(noiseerasar PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# where `suspects` finds tools/draw_suspects.py (override with NE_TOOLS_DIR)
target_compile_definitions(noiseerasar PRIVATE NE_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools")
# `cmake --install build --prefix PREFIX` puts the binary in PREFIX/bin
install(TARGETS noiseerasar RUNTIME DESTINATION bin)
