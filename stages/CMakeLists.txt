# One folder per stage: a library (the work, tested directly) and a thin endoproto-<stage> main.
# ENDOPROTO_STAGES (a ;-list) builds only the named stages, for quick work on one part.
set(ENDOPROTO_STAGES "" CACHE STRING "Stages to build (empty: all)")
file(GLOB ENDOPROTO_STAGE_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT ENDOPROTO_STAGE_DIRS)
foreach(dir ${ENDOPROTO_STAGE_DIRS})
  get_filename_component(stage ${dir} NAME)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    if(ENDOPROTO_STAGES STREQUAL "" OR stage IN_LIST ENDOPROTO_STAGES)
      add_subdirectory(${dir})
    endif()
  endif()
endforeach()
