add_library(endoproto_simulate STATIC
  chain_model.cpp
  chain_data.cpp
  dynamics.cpp
  sma_actuator.cpp
  contact.cpp
  model_from_design.cpp
  simulator.cpp
  step_response.cpp
  duct_run.cpp
  follow.cpp)
target_include_directories(endoproto_simulate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_simulate PUBLIC endoproto_formats Eigen3::Eigen)

add_executable(endoproto-simulate main.cpp)
target_link_libraries(endoproto-simulate PRIVATE endoproto_simulate endoproto_cli nlohmann_json::nlohmann_json)

# The CLI test runs the executable: build it first. Deferred to the end of the configuration,
# when the test targets exist.
function(endoproto_simulate_cli_test_dependency)
  if(TARGET test_simulate_cli)
    add_dependencies(test_simulate_cli endoproto-simulate)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL endoproto_simulate_cli_test_dependency)
