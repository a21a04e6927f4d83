# ne_train: the training loop, strategies (ce, coteach, sop), selection, MoE fine-tuning, evaluation.
file(GLOB_RECURSE NE_TRAIN_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ne_train STATIC ${NE_TRAIN_SRC} ${PROJECT_SOURCE_DIR}/cmake/pch_anchor.cpp)
target_link_libraries(ne_train PUBLIC ne_data ne_models ne_noise ne_dist)
ne_use_torch_pch(ne_train)
