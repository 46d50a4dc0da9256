# endoproto_report: pictures of a case for its report. Slices of the volume through chosen points
# with the lumen mask's contour and the centreline drawn over them (OpenCV, kept PRIVATE in
# slice_overlay.cpp); the library reads and writes no file.
add_library(endoproto_report STATIC
  slice_plane.cpp
  slice_points.cpp
  slice_overlay.cpp)
target_include_directories(endoproto_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_report
  PUBLIC endoproto_formats
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)

add_executable(endoproto-slices main.cpp)
target_link_libraries(endoproto-slices PRIVATE endoproto_large_pages endoproto_report endoproto_cli nlohmann_json::nlohmann_json)

# The program's test runs the built executable.
function(endoproto_report_test_links)
  if(TARGET test_slices_cli)
    add_dependencies(test_slices_cli endoproto-slices)
    target_link_libraries(test_slices_cli PRIVATE opencv_core opencv_imgcodecs)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL endoproto_report_test_links)
