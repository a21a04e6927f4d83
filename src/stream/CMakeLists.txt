# ne_stream: online inference over a skeleton stream (`noiseerasar stream`, `bench --stream`):
# the torch-free frame parser, window buffer and session loop (fuzzed, cmake/fuzz.cmake), the
# predictor (the evaluation view and the model) and its latency benchmark.
file(GLOB NE_STREAM_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_stream STATIC ${NE_STREAM_SRC} ${PROJECT_SOURCE_DIR}/cmake/pch_anchor.cpp)
target_link_libraries(ne_stream PUBLIC ne_train)
ne_use_torch_pch(ne_stream)
