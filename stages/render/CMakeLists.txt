# endoproto_render: the virtual endoscope (cameras, camera paths, headlight, ray casting) and the
# outside overview (overview*.cpp). Embree stays PRIVATE inside renderer.cpp and overview.cpp (and
# embree_ray.hpp, which only they include); the library reads and writes no file. Frame output (PNG, MP4 through OpenCV) and the overview's
# colour bar are a library of their own for the two programs and their tests.
# The duct as it moved in a run (no ray casting): for the renderer and for the simulator's
# ParaView series of the moving duct.
add_library(endoproto_moving_duct STATIC moving_duct.cpp)
target_include_directories(endoproto_moving_duct PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_moving_duct PUBLIC endoproto_formats)

add_library(endoproto_render STATIC
  camera.cpp
  headlight.cpp
  camera_path.cpp
  head_camera.cpp
  tile_pool.cpp
  renderer.cpp
  colour_scale.cpp
  overview.cpp
  overview_scene.cpp)
target_include_directories(endoproto_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_render
  PUBLIC endoproto_formats endoproto_moving_duct
  PRIVATE embree Threads::Threads)

add_library(endoproto_render_output STATIC frame_output.cpp overview_legend.cpp)
target_include_directories(endoproto_render_output PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_render_output
  PUBLIC endoproto_render
  PRIVATE endoproto_formats opencv_core opencv_imgcodecs opencv_imgproc opencv_videoio)

add_executable(endoproto-render main.cpp)
target_link_libraries(endoproto-render PRIVATE endoproto_large_pages endoproto_render endoproto_render_output endoproto_cli)

# For scripts/bench-render.
if(ENDOPROTO_BUILD_BENCHMARKS)
  add_executable(endoproto-render-bench bench_render.cpp)
  target_link_libraries(endoproto-render-bench PRIVATE endoproto_large_pages endoproto_render endoproto_render_output
                        endoproto_cli opencv_core opencv_imgcodecs opencv_imgproc)
endif()

# Tests of the frame output and of the program: link the output library, build the program first.
# The head-camera test compares with the simulator's own kinematics when that stage is built.
# Deferred to the end of the configuration, when the test targets exist.
function(endoproto_render_test_links)
  if(TARGET test_render_output)
    target_link_libraries(test_render_output PRIVATE endoproto_render_output opencv_core opencv_imgcodecs
                          opencv_videoio)
  endif()
  if(TARGET test_render_cli)
    add_dependencies(test_render_cli endoproto-render)
    target_link_libraries(test_render_cli PRIVATE endoproto_render_output opencv_core opencv_imgcodecs)
  endif()
  if(TARGET test_head_camera AND TARGET endoproto_simulate)
    target_link_libraries(test_head_camera PRIVATE endoproto_simulate)
    target_compile_definitions(test_head_camera PRIVATE ENDOPROTO_HAVE_SIMULATE=1)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL endoproto_render_test_links)
