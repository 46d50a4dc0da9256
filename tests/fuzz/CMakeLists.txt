# libFuzzer harnesses, one per reader (fuzz_<name>.cpp), built only with clang and
# ENDOPROTO_FUZZ=ON: the top-level CMakeLists.txt then compiles everything with
# -fsanitize=fuzzer-no-link,address,undefined so the readers carry the fuzzer's coverage.
# scripts/fuzz configures, builds and runs them; their binaries land in <build>/fuzz/.
file(GLOB ENDOPROTO_FUZZ_HARNESSES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
set(ENDOPROTO_FUZZ_TARGETS "")
foreach(src ${ENDOPROTO_FUZZ_HARNESSES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE endoproto_formats)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  list(APPEND ENDOPROTO_FUZZ_TARGETS ${name})
endforeach()
# The navigation session's message parser is a stage's (stages/navigate), but needs formats/ alone:
# its two sources are built into the harness, since the fuzz build configures no stage.
if(TARGET fuzz_client_message)
  target_sources(fuzz_client_message PRIVATE ${PROJECT_SOURCE_DIR}/stages/navigate/messages.cpp
                                             ${PROJECT_SOURCE_DIR}/stages/simulate/live_command.cpp)
endif()
add_custom_target(fuzz_harnesses DEPENDS ${ENDOPROTO_FUZZ_TARGETS})

# Writes the seed corpus (tests/fuzz/corpus/) with the project's own writers, GDCM and OpenCV;
# tests/fuzz/make_corpus.py adds the files written by independent tools (VTK, nibabel).
add_executable(fuzz_make_corpus make_corpus.cpp)
target_link_libraries(fuzz_make_corpus PRIVATE endoproto_formats opencv_core opencv_imgcodecs gdcmMSFF)
target_include_directories(fuzz_make_corpus PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(fuzz_make_corpus PRIVATE ENDOPROTO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(fuzz_make_corpus PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
