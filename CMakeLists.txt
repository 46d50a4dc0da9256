cmake_minimum_required(VERSION 3.25)
# C is enabled because VTK-backed PCL components (pulled in by some PCL configs) require it.
project(endoproto VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(ENDOPROTO_BUILD_TESTS "Build the test suite" ON)
# The programs of scripts/bench-*; no test runs them (the sanitizer build leaves them out).
option(ENDOPROTO_BUILD_BENCHMARKS "Build the benchmark programs" ON)
option(ENDOPROTO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ENDOPROTO_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only; scripts/fuzz)" OFF)

add_compile_options(-Wall -Wextra)
if(ENDOPROTO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ENDOPROTO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "ENDOPROTO_FUZZ needs clang's libFuzzer: configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Everything the harnesses link carries the fuzzer's coverage instrumentation, and the
  # sanitizers turn silent memory errors and undefined behaviour into crashes libFuzzer saves.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Link-time optimisation of the programs that run the chain's solver (endoproto_solver_lto):
# the step's loop calls across the solver's files (dynamics, contact, SMA actuators,
# simulator); inlined across them it runs about 8 % faster (bench-simulate). GCC only, and not
# under the sanitizers. The solver library's objects are fat (they keep their machine code as
# well), so the tests and every other program link it as usual.
option(ENDOPROTO_SOLVER_LTO "Link-time optimisation of the solver's programs (GCC)" ON)
set(ENDOPROTO_LTO_FLAGS "")
if(ENDOPROTO_SOLVER_LTO AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND NOT ENDOPROTO_SANITIZE AND NOT ENDOPROTO_FUZZ)
  set(ENDOPROTO_LTO_FLAGS -flto=auto)
endif()
# A library whose objects carry the solver's code: fat LTO objects. Every program that links it
# gets -fno-lto unless it is a solver program (endoproto_solver_lto_program): otherwise the
# linker plugin would optimise each test's link whole (30 s apiece on two cores).
function(endoproto_solver_lto_objects target)
  if(ENDOPROTO_LTO_FLAGS)
    target_compile_options(${target} PRIVATE ${ENDOPROTO_LTO_FLAGS} -ffat-lto-objects)
    target_link_options(${target} INTERFACE
                        "$<IF:$<BOOL:$<TARGET_PROPERTY:ENDOPROTO_SOLVER_PROGRAM>>,${ENDOPROTO_LTO_FLAGS},-fno-lto>")
  endif()
endfunction()
function(endoproto_solver_lto_program target)
  set_target_properties(${target} PROPERTIES ENDOPROTO_SOLVER_PROGRAM ON)
endfunction()

# Eigen must be found in config mode before CGAL, whose FindEigen3 module defines no Eigen3::Eigen.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgcodecs imgproc videoio)
find_package(GDCM 3.0 REQUIRED)
find_package(CGAL 5.5 REQUIRED)
find_package(embree 3.13 REQUIRED)
find_package(fcl 0.7 REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search filters)

add_subdirectory(formats)
add_subdirectory(stages)

if(ENDOPROTO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(ENDOPROTO_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
