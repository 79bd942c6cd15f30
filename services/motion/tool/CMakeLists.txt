# ardop-ik: FK / IK of one arm on the command line (build/bin/ardop-ik); no LCM.
add_executable(ardop-ik ardop_ik_main.cpp)
target_link_libraries(ardop-ik PRIVATE ardop_ik)
