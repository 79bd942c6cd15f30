# bench_motion: the IK, KDL and planning figures of issue 3 (make bench ->
# build/bench/motion.json). KDL is a benchmark-only dependency.
find_package(orocos_kdl QUIET)
if(orocos_kdl_FOUND)
  ardop_bench(motion SOURCES bench_motion.cpp bench_planning.cpp bench_moves.cpp
    LIBS ardop_planning ${orocos_kdl_LIBRARIES})
  target_include_directories(bench_motion SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
else()
  message(WARNING "orocos_kdl (liborocos-kdl-dev) not found: no bench_motion")
endif()
