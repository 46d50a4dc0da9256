add_library(endoproto_convert STATIC convert.cpp)
target_include_directories(endoproto_convert PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_convert PUBLIC endoproto_formats)

add_executable(endoproto-convert main.cpp)
target_link_libraries(endoproto-convert PRIVATE endoproto_large_pages endoproto_convert endoproto_cli)
