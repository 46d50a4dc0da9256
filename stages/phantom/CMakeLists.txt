# endoproto_phantom: synthetic duct phantoms with known truth (library), and endoproto-phantom.
add_library(endoproto_phantom STATIC
  bias_field.cpp
  phantom.cpp
  phantom_design.cpp
  phantom_params.cpp
  phantom_render.cpp
  truth_centreline.cpp
  tube_curve.cpp
  tube_distance.cpp)
target_include_directories(endoproto_phantom PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_phantom PUBLIC endoproto_formats PRIVATE Threads::Threads)

add_executable(endoproto-phantom main.cpp)
target_link_libraries(endoproto-phantom PRIVATE endoproto_large_pages endoproto_phantom endoproto_cli CLI11::CLI11)
