add_library(endoproto_simulate STATIC
  chain_model.cpp
  chain_data.cpp
  dynamics.cpp
  sma_actuator.cpp
  contact.cpp
  model_from_design.cpp
  simulator.cpp
  step_response.cpp)
target_include_directories(endoproto_simulate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_simulate PUBLIC endoproto_formats Eigen3::Eigen)
