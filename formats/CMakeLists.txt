# endoproto_formats: every artefact type that flows between stages and its file encodings.
# Sources are globbed per folder so that adding an encoding is adding a file.
file(GLOB ENDOPROTO_FORMATS_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/volume_io/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh_io/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/centreline_io/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/vtk/*.cpp)

add_library(endoproto_formats STATIC ${ENDOPROTO_FORMATS_SOURCES})
target_include_directories(endoproto_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_formats
  PUBLIC Eigen3::Eigen
  PRIVATE ZLIB::ZLIB nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs gdcmMSFF gdcmDSED)
