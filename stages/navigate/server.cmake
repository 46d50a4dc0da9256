# endoproto-navigate: the server (Boost.Beast, header-only from Debian's libboost-dev), the head
# camera's frame stream, and the page built into the program.

# The page: web/ and the files of its npm packages that it imports (web/package-lock.json pins
# them; scripts/install-deps runs npm ci), turned into a generated source at build time.
set(ENDOPROTO_WEB_DIR ${PROJECT_SOURCE_DIR}/web)
set(ENDOPROTO_THREE_DIR ${ENDOPROTO_WEB_DIR}/node_modules/three)
if(NOT EXISTS ${ENDOPROTO_THREE_DIR}/build/three.module.js)
  message(FATAL_ERROR "web/node_modules is missing: run scripts/install-deps (it runs npm ci in web/)")
endif()
find_package(Boost 1.74 REQUIRED)
set(ENDOPROTO_WEB_ASSETS
  /index.html=${ENDOPROTO_WEB_DIR}/index.html
  /navigate.css=${ENDOPROTO_WEB_DIR}/navigate.css
  /navigate.js=${ENDOPROTO_WEB_DIR}/navigate.js
  /view3d.js=${ENDOPROTO_WEB_DIR}/view3d.js
  /strip_chart.js=${ENDOPROTO_WEB_DIR}/strip_chart.js
  /controls.js=${ENDOPROTO_WEB_DIR}/controls.js
  /vendor/three/three.module.js=${ENDOPROTO_THREE_DIR}/build/three.module.js
  /vendor/three/three.core.js=${ENDOPROTO_THREE_DIR}/build/three.core.js
  /vendor/three/addons/controls/OrbitControls.js=${ENDOPROTO_THREE_DIR}/examples/jsm/controls/OrbitControls.js
  /vendor/three/LICENSE=${ENDOPROTO_THREE_DIR}/LICENSE)
set(asset_files "")
foreach(a ${ENDOPROTO_WEB_ASSETS})
  string(REGEX REPLACE "^[^=]*=" "" f ${a})
  list(APPEND asset_files ${f})
endforeach()
add_executable(endoproto-embed-files embed_files.cpp)
set(web_assets_cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets_data.cpp)
add_custom_command(OUTPUT ${web_assets_cpp}
  COMMAND endoproto-embed-files ${web_assets_cpp} ${ENDOPROTO_WEB_ASSETS}
  DEPENDS endoproto-embed-files ${asset_files}
  COMMENT "Embedding the navigation page" VERBATIM)

add_library(endoproto_navigate_server STATIC
  server.cpp
  web_assets.cpp
  ${web_assets_cpp}
  frame_message.cpp
  mesh_message.cpp
  realtime_session.cpp
  frame_stream.cpp
  state_message.cpp
  navigation_backend.cpp)
target_include_directories(endoproto_navigate_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_navigate_server
  PUBLIC endoproto_navigate_core endoproto_render endoproto_formats Threads::Threads
  PRIVATE Boost::headers nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs opencv_imgproc)
# One I/O thread runs Asio's handlers; no Boost library is linked.
target_compile_definitions(endoproto_navigate_server PRIVATE BOOST_ASIO_NO_DEPRECATED)

add_executable(endoproto-navigate main.cpp)
target_link_libraries(endoproto-navigate PRIVATE endoproto_large_pages endoproto_navigate_server endoproto_cli)

# The program's own pieces are tested in tests/navigate/test_navigate_web.cpp. Deferred to the end
# of the configuration, when the test targets exist.
function(endoproto_navigate_test_links)
  if(TARGET test_navigate_web)
    target_link_libraries(test_navigate_web PRIVATE endoproto_navigate_server)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL endoproto_navigate_test_links)
