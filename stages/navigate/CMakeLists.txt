# endoproto_navigate_core: what the server needs of the live session (stages/simulate's
# live_session) without any network: the client's messages and their parser, the recorder.
add_library(endoproto_navigate_core STATIC
  messages.cpp
  recorder.cpp)
target_include_directories(endoproto_navigate_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_navigate_core PUBLIC endoproto_live_session endoproto_formats Eigen3::Eigen)

# The program, its server and its page.
include(${CMAKE_CURRENT_SOURCE_DIR}/server.cmake)
