# Every tests/<area>/test_<name>.cpp is one GoogleTest executable, discovered by ctest.
# Test code finds the repository and the shared real data through these definitions.
set(ENDOPROTO_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder holding vmtk-aorta/ (read-only real data)")

# Every suite reuses one precompiled header of GoogleTest, Eigen and the standard library: most
# of a test's compile time goes into parsing them. The header is built by an executable (a test
# program with no test) so that its code model (-fPIE) and definitions are the suites' own.
add_executable(endoproto_test_pch support/precompiled.cpp)
target_link_libraries(endoproto_test_pch PRIVATE GTest::gtest_main Eigen3::Eigen)
target_compile_definitions(endoproto_test_pch PRIVATE
  ENDOPROTO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ENDOPROTO_SHARED_DATA="${ENDOPROTO_SHARED_DATA_DIR}"
  ENDOPROTO_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
target_precompile_headers(endoproto_test_pch PRIVATE
  <gtest/gtest.h> <Eigen/Core> <Eigen/Geometry> <algorithm> <cmath> <cstdio> <cstdlib> <filesystem>
  <fstream> <functional> <map> <numbers> <optional> <random> <sstream> <string> <vector>)

# Sets `result` ON when every named target is configured (a build of some stages only,
# ENDOPROTO_STAGES, leaves the tests that run the others out), OFF otherwise.
function(endoproto_all_targets result)
  set(all ON)
  foreach(t ${ARGN})
    if(NOT TARGET ${t})
      set(all OFF)
    endif()
  endforeach()
  set(${result} ${all} PARENT_SCOPE)
endfunction()

function(endoproto_gtest source)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_precompile_headers(${name} REUSE_FROM endoproto_test_pch)
  target_link_libraries(${name} PRIVATE GTest::gtest_main Eigen3::Eigen ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    ENDOPROTO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ENDOPROTO_SHARED_DATA="${ENDOPROTO_SHARED_DATA_DIR}"
    ENDOPROTO_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(name IN_LIST ENDOPROTO_SERIAL_GTESTS)
    gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/tests DISCOVERY_TIMEOUT 60
                         PROPERTIES RUN_SERIAL ON)
  else()
    gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/tests DISCOVERY_TIMEOUT 60)
  endif()
endfunction()
# Suites whose tests take both cores (mpirun of 2 and 3 ranks, 2 threads each): run alone, so
# that ctest -j2 does not run them beside another test.
set(ENDOPROTO_SERIAL_GTESTS test_optimise_run_control test_cohort_cli)

file(GLOB ENDOPROTO_FORMAT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/formats/test_*.cpp)
foreach(t ${ENDOPROTO_FORMAT_TESTS})
  endoproto_gtest(${t} endoproto_formats)
endforeach()
# These tests write their fixtures with OpenCV and GDCM directly, whose headers endoproto_formats
# keeps private.
foreach(t test_slice_stack test_dicom_series test_dicom_multiframe test_png_encode)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE opencv_core opencv_imgcodecs gdcmMSFF)
  endif()
endforeach()

# Stage tests: tests/stages/<stage>/test_*.cpp link endoproto_<stage>; tests/stages/common/ links
# stages/common's library, endoproto_cli.
file(GLOB ENDOPROTO_STAGE_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stages/*)
foreach(dir ${ENDOPROTO_STAGE_TEST_DIRS})
  if(IS_DIRECTORY ${dir})
    get_filename_component(stage ${dir} NAME)
    set(library endoproto_${stage})
    if(stage STREQUAL "common")
      set(library endoproto_cli)
    endif()
    if(NOT TARGET ${library})
      continue()
    endif()
    file(GLOB stage_tests CONFIGURE_DEPENDS ${dir}/test_*.cpp)
    foreach(t ${stage_tests})
      endoproto_gtest(${t} ${library} endoproto_formats)
    endforeach()
  endif()
endforeach()

# The live session (stages/simulate/live_session) and the navigation core over it (stages/navigate,
# library endoproto_navigate_core): their tests
# make their ducts with the phantom library and check the session against the renderer's
# kinematics and program.
if(TARGET endoproto_navigate_core AND TARGET endoproto_phantom AND TARGET endoproto_render)
  file(GLOB ENDOPROTO_NAVIGATE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/navigate/test_*.cpp)
  foreach(t ${ENDOPROTO_NAVIGATE_TESTS})
    endoproto_gtest(${t} endoproto_navigate_core endoproto_phantom endoproto_formats)
  endforeach()
  target_link_libraries(test_session PRIVATE endoproto_render)
  # The replay test runs endoproto-simulate --replay and the recorded trajectory through
  # endoproto-render.
  if(TARGET test_replay)
    foreach(program endoproto-simulate endoproto-render)
      if(TARGET ${program})
        add_dependencies(test_replay ${program})
      endif()
    endforeach()
  endif()
endif()

# endoproto-navigate itself: under bad WebSocket clients (python3-websocket) and in headless
# Chromium through WebDriver (chromium-driver, python3-selenium; skipped when absent). Each makes
# the s-tube sample's duct with the pipeline's first stages; the browser test replays its recorded
# session with endoproto-simulate --replay, and runs alone (the browser's frame rate is checked).
endoproto_all_targets(ENDOPROTO_HAVE_NAVIGATE endoproto-navigate endoproto-phantom endoproto-devoxelise
                      endoproto-centreline endoproto-simulate)
if(ENDOPROTO_HAVE_NAVIGATE)
  foreach(t server browser)
    add_test(NAME navigate.${t} COMMAND ${ENDOPROTO_PEER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/navigate/test_navigate_${t}.py
             --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --work ${CMAKE_BINARY_DIR}/tests/navigate-work/${t})
  endforeach()
  set_tests_properties(navigate.server PROPERTIES TIMEOUT 120)
  set_tests_properties(navigate.browser PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL ON TIMEOUT 300)
endif()

# The programs' operator new, tested in a program of its own.
if(TARGET test_large_pages)
  target_link_libraries(test_large_pages PRIVATE endoproto_large_pages)
endif()

# The optimiser's follower runs on centrelines our own centreline stage makes.
if(TARGET test_follower_entry AND TARGET endoproto_centreline)
  target_link_libraries(test_follower_entry PRIVATE endoproto_centreline)
endif()
# So does follow in the simulator.
if(TARGET test_follow_own_centreline AND TARGET endoproto_centreline)
  target_link_libraries(test_follow_own_centreline PRIVATE endoproto_centreline)
endif()

# The no-allocation checks count heap allocations through one replaced global operator new.
foreach(t test_simulator test_self_collision)
  if(TARGET ${t})
    target_sources(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support/allocation_counter.cpp)
  endif()
endforeach()

# Peer tests: real third-party readers (python3-vtk9, python3-nibabel) read what we write.
# Debian's interpreter is named explicitly: the peers are Debian packages, and a user's PATH may
# put another python3 first.
set(ENDOPROTO_PEER_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with vtk and nibabel")
file(GLOB ENDOPROTO_PEER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/peers/test_*.py)
foreach(t ${ENDOPROTO_PEER_TESTS})
  get_filename_component(name ${t} NAME_WE)
  add_test(NAME peer.${name} COMMAND ${ENDOPROTO_PEER_PYTHON} ${t}
           --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --data ${ENDOPROTO_SHARED_DATA_DIR}
           --work ${CMAKE_BINARY_DIR}/tests/peer-work/${name})
endforeach()

# Hardening: tests/hardening/test_*.cpp run the programs under injected faults (unwritable
# folder, full disk, SIGKILL), memory limits and twice for determinism; a program this build
# leaves out (ENDOPROTO_STAGES) is skipped.
file(GLOB ENDOPROTO_HARDENING_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hardening/test_*.cpp)
foreach(t ${ENDOPROTO_HARDENING_TESTS})
  endoproto_gtest(${t} endoproto_cli nlohmann_json::nlohmann_json ZLIB::ZLIB)
endforeach()

# Pipeline: the Makefile's dependency graph on the sample case (a real run, then make -q/-n), and
# its report opened in headless Chromium (skipped when Chromium is absent). They need every
# program, so a build of some stages only (ENDOPROTO_STAGES) leaves them out.
endoproto_all_targets(ENDOPROTO_HAVE_PIPELINE endoproto-phantom endoproto-convert endoproto-devoxelise
                      endoproto-centreline endoproto-simulate endoproto-optimise endoproto-render endoproto-slices)
if(ENDOPROTO_HAVE_PIPELINE)
  set(work ${CMAKE_BINARY_DIR}/tests/pipeline-work)
  add_test(NAME pipeline.make COMMAND ${ENDOPROTO_PEER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/test_pipeline_make.py
           --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --work ${work})
  set_tests_properties(pipeline.make PROPERTIES FIXTURES_SETUP pipeline_report RUN_SERIAL ON TIMEOUT 900)
  add_test(NAME pipeline.report_chromium COMMAND ${ENDOPROTO_PEER_PYTHON}
           ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/test_report_chromium.py --work ${work})
  set_tests_properties(pipeline.report_chromium PROPERTIES FIXTURES_REQUIRED pipeline_report SKIP_RETURN_CODE 77)
  add_test(NAME pipeline.case_simulations COMMAND ${ENDOPROTO_PEER_PYTHON}
           ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/test_case_simulations.py --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
           --work ${CMAKE_BINARY_DIR}/tests/case-simulations-work --shared-data ${ENDOPROTO_SHARED_DATA_DIR}
           aorta helix s-tube y-bifurcation)
  set_tests_properties(pipeline.case_simulations PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
  # scripts/reproduce-paper on its reduced budget: the page's table, a verdict per row, incremental.
  add_test(NAME pipeline.reproduce_paper COMMAND ${ENDOPROTO_PEER_PYTHON}
           ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/test_reproduce_paper.py --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
           --work ${CMAKE_BINARY_DIR}/tests/reproduce-paper-work)
  set_tests_properties(pipeline.reproduce_paper PROPERTIES TIMEOUT 300)
  # Cohorts (scripts/cohort): three tiny cases through local make, then the same cohort as a Slurm
  # job array on a one-node cluster the test starts itself (skipped when not root or without Slurm).
  set(cohort_work ${CMAKE_BINARY_DIR}/tests/cohort-work)
  add_test(NAME pipeline.cohort COMMAND ${ENDOPROTO_PEER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/test_cohort.py
           --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --work ${cohort_work})
  set_tests_properties(pipeline.cohort PROPERTIES FIXTURES_SETUP cohort_local RUN_SERIAL ON TIMEOUT 600)
  add_test(NAME pipeline.cohort_slurm COMMAND ${ENDOPROTO_PEER_PYTHON}
           ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/test_cohort_slurm.py --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
           --work ${cohort_work})
  set_tests_properties(pipeline.cohort_slurm PROPERTIES FIXTURES_REQUIRED cohort_local RUN_SERIAL ON
                       SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
