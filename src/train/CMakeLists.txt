# src/train: one static library per layer, each linked to the one below it, lowest first:
#   ne_train_engine     config, pretrain_config (the root's files) and engine/: the Trainer, the
#                       Method interface, observers, the epoch plan, the process strategy
#   ne_train_select     select/: the Selector, noise-rate estimates, kNN, suspects, the noise-rate observer
#   ne_train_pretrain   pretrain/: MoCo's pieces, views, the encoder readout, the pretraining recipe
#   ne_train_methods    methods/: ce, coteach, sop, moe, moco, the factory and run_training
#   ne_train_baselines  baselines/: NPC
#   ne_train_pipeline   pipeline/: run's graph of stages, the MoE fine-tuner, the ensemble, the summary
# ne_train is all of them. cmake/train_layers.cmake fails the configure on an include against this
# order (an include cycle between the libraries), naming the file and the line.
include(train_layers)
ne_check_train_layers(${CMAKE_CURRENT_SOURCE_DIR})
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cmake/train_layers.cmake)

set(below ne_data ne_models ne_noise ne_dist)
foreach(layer IN LISTS NE_TRAIN_LAYERS)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*.cpp)
  if(layer STREQUAL "engine")
    file(GLOB root_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
    list(APPEND srcs ${root_srcs})
  endif()
  add_library(ne_train_${layer} STATIC ${srcs} ${PROJECT_SOURCE_DIR}/cmake/pch_anchor.cpp)
  target_link_libraries(ne_train_${layer} PUBLIC ${below})
  ne_use_torch_pch(ne_train_${layer})
  set(below ne_train_${layer})
endforeach()
add_library(ne_train INTERFACE)
target_link_libraries(ne_train INTERFACE ${below})
