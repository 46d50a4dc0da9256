add_library(endoproto_convert STATIC convert.cpp)
target_include_directories(endoproto_convert PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_convert PUBLIC endoproto_formats)

add_executable(endoproto-convert main.cpp)
target_link_libraries(endoproto-convert PRIVATE endoproto_large_pages endoproto_convert endoproto_cli)

# The program's test runs the built executable.
function(endoproto_convert_test_links)
  if(TARGET test_convert_dicom_cli)
    add_dependencies(test_convert_dicom_cli endoproto-convert)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL endoproto_convert_test_links)
