# `ertvr`: the launcher and client for users (render, info, resample, keygen, serve). The measurement
# harnesses are `ertvr-lab` (lab/), which `ertvr bench ...` and the others run from the same folder.
add_library(ertvr_cli STATIC cli_parse.cpp frame_options_cli.cpp)
target_include_directories(ertvr_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_cli PUBLIC CLI11::CLI11 ertvr_proto)

add_executable(ertvr
  main.cpp
  render_command.cpp
  info_command.cpp
  resample_command.cpp
  keygen_command.cpp
  cluster_options.cpp
  serve_command.cpp
  live_request.cpp
  live_session.cpp
  volume_overview.cpp
  sequential_reference.cpp
  viewer_server.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp)
target_include_directories(ertvr PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The viewer page's files, embedded as bytes at build time (no install folder, no page build step).
file(GLOB viewer_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/*)
string(REPLACE ";" "|" viewer_file_list "${viewer_files}")  # one argument through the shell
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp -DFILES=${viewer_file_list}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_viewer.cmake
  DEPENDS ${viewer_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_viewer.cmake
  COMMENT "Embedding the viewer page"
  VERBATIM)
# civetweb (Debian's libcivetweb-dev) for HTTP and WebSocket; its CMake package names a server
# executable Debian ships apart, so the library is found directly.
find_path(CIVETWEB_INCLUDE_DIR civetweb.h REQUIRED)
find_library(CIVETWEB_LIBRARY civetweb REQUIRED)
target_include_directories(ertvr PRIVATE ${CIVETWEB_INCLUDE_DIR})
target_link_libraries(ertvr PRIVATE ertvr_cli ertvr_launcher ertvr_image_file ${CIVETWEB_LIBRARY})
# A --local run starts these from the folder of ertvr; `ertvr bench` and the other harnesses run ertvr-lab there.
add_dependencies(ertvr ertvr-render ertvr-composite ertvr-lab)

add_subdirectory(lab)
