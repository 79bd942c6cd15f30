# ardop-ik: FK / IK of one arm on the command line (build/bin/ardop-ik); no LCM.
add_executable(ardop-ik ardop_ik_main.cpp)
target_link_libraries(ardop-ik PRIVATE ardop_ik)

# ardop_workspace: where an arm can grasp (IK, limits, body and table clearance).
add_library(ardop_workspace src/workspace.cpp)
target_include_directories(ardop_workspace PUBLIC include)
target_link_libraries(ardop_workspace PUBLIC ardop_planning ardop_scene)

# ardop-workspace: draws an arm's reachable area over a scene as a PNG; no LCM.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(ardop-workspace ardop_workspace_main.cpp)
target_link_libraries(ardop-workspace PRIVATE ardop_workspace ardop_scene ${OpenCV_LIBS})
target_include_directories(ardop-workspace SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ardop-workspace PRIVATE ardop_runtime)
target_compile_definitions(ardop-workspace PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
