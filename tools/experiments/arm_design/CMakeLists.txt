# ardop_arm_design: the section 2.3 torque study (pure); ardop-arm-design: its
# offline program, a table, the feasible range and a PNG like Fig. 7 (no LCM).
add_library(ardop_arm_design src/arm_design.cpp)
target_include_directories(ardop_arm_design PUBLIC include)
target_link_libraries(ardop_arm_design PUBLIC ardop_description)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(ardop-arm-design src/ardop_arm_design_main.cpp)
target_link_libraries(ardop-arm-design PRIVATE ardop_arm_design opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(ardop-arm-design PRIVATE ${OpenCV_INCLUDE_DIRS})
