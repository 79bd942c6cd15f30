# viewer/: ardop-view (issue 13), the browser view of the robot.
#   ardop_viewer_core    protocol and state: WebSocket codec, scene tree, poses,
#                        voxels, plans, page commands (no sockets, no LCM instance)
#   ardop_viewer_server  HTTP + WebSocket server on POSIX sockets
#   ardop-view           the process (build/bin/ardop-view)
#   bench_view           build/bench/view.json
#   view_screenshot      pictures of the page while a command runs (build/tools)
find_package(nlohmann_json 3 REQUIRED)
find_package(octomap REQUIRED)
# three.js comes from Debian's libjs-three; nothing is fetched at run time.
find_path(ARDOP_THREE_DIR three.min.js PATHS /usr/share/javascript/three NO_DEFAULT_PATH)
if(NOT ARDOP_THREE_DIR)
  message(WARNING "three.min.js not found (apt-get install libjs-three, or make deps): the page will not draw")
  set(ARDOP_THREE_DIR /usr/share/javascript/three)
endif()
set(ARDOP_VIEWER_WEB_DIR ${CMAKE_CURRENT_SOURCE_DIR}/web)

add_library(ardop_viewer_core core/src/websocket.cpp core/src/viewer_state.cpp)
target_include_directories(ardop_viewer_core PUBLIC core/include)
target_include_directories(ardop_viewer_core SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(ardop_viewer_core PUBLIC ardop_planning ardop_lcmtypes nlohmann_json::nlohmann_json
  PRIVATE ${OCTOMAP_LIBRARIES})

add_library(ardop_viewer_server server/src/server.cpp)
target_include_directories(ardop_viewer_server PUBLIC server/include)
target_link_libraries(ardop_viewer_server PUBLIC ardop_viewer_core ardop_runtime)

add_executable(ardop-view ardop_view_main.cpp)
target_link_libraries(ardop-view PRIVATE ardop_viewer_server ardop_runtime)
target_compile_definitions(ardop-view PRIVATE
  ARDOP_VIEWER_WEB_DIR="${ARDOP_VIEWER_WEB_DIR}" ARDOP_THREE_DIR="${ARDOP_THREE_DIR}")

# Test and benchmark support: WebSocket client, child processes, DevTools, PNG.
find_package(PNG REQUIRED)
add_library(ardop_viewer_testing testing/src/testing.cpp)
target_include_directories(ardop_viewer_testing PUBLIC testing/include)
target_link_libraries(ardop_viewer_testing PUBLIC ardop_viewer_core nlohmann_json::nlohmann_json
  PRIVATE PNG::PNG)

ardop_bench(view SOURCES bench/bench_view.cpp LIBS ardop_viewer_testing ardop_runtime ardop_scene)
target_include_directories(bench_view SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(bench_view PRIVATE ${OCTOMAP_LIBRARIES})
target_compile_definitions(bench_view PRIVATE ARDOP_VIEW_BINARY="$<TARGET_FILE:ardop-view>")
add_dependencies(bench_view ardop-view)

# Pictures of the page while a command runs on the same isolated bus (README).
add_executable(view_screenshot tools/view_screenshot.cpp)
target_link_libraries(view_screenshot PRIVATE ardop_viewer_testing)
target_compile_definitions(view_screenshot PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  ARDOP_VIEW_BINARY="$<TARGET_FILE:ardop-view>")
set_target_properties(view_screenshot PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tools)
add_dependencies(view_screenshot ardop-view)
