# One folder per stage: a library (the work, tested directly) and a thin endoproto-<stage> main.
file(GLOB ENDOPROTO_STAGE_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT ENDOPROTO_STAGE_DIRS)
foreach(dir ${ENDOPROTO_STAGE_DIRS})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
