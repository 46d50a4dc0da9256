# endoproto_navigate_core: the live navigation session without any network (session, command
# messages and their parser, recorder, replay). The program and its server are built on top.
add_library(endoproto_navigate_core STATIC
  command.cpp
  messages.cpp
  session.cpp
  recorder.cpp
  replay.cpp)
target_include_directories(endoproto_navigate_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_navigate_core PUBLIC endoproto_simulate endoproto_formats Eigen3::Eigen)

# The program, its server and its page.
include(${CMAKE_CURRENT_SOURCE_DIR}/server.cmake)
