# Tests of ardop-localize (section 3.1): its pure logic, and the program end to
# end in lock-step simulation with a few trials (on the isolated bus it makes).
ardop_gtest(test_localize LABEL experiments SOURCES test_localize.cpp LIBS ardop_localize)
add_dependencies(test_localize ardop-localize ardop-sim ardop-controller ardop-vision)
ardop_script_test(test_localize_sim LABEL experiments TIMEOUT 300
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_localize_sim.sh)
