# Shared by every stage's main: the command-line contract (exit codes, --version, --quiet).
add_library(endoproto_cli STATIC cli_main.cpp memory_limit.cpp points_arg.cpp)
target_include_directories(endoproto_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_cli PUBLIC CLI11::CLI11 nlohmann_json::nlohmann_json endoproto_formats)
target_compile_definitions(endoproto_cli PRIVATE ENDOPROTO_VERSION="${PROJECT_VERSION}")

# Huge-page advice for big blocks (large_pages.cpp): an object library, so that each program
# links the replacement operator new explicitly; the stage libraries and the tests do not.
add_library(endoproto_large_pages OBJECT large_pages.cpp)
