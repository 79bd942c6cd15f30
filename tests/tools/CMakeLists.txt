# Tools tests: ardop-spy's pure core (schema, fingerprints, dynamic codec,
# text, channel table), ardop-spy itself on an isolated bus, and lcm-spy
# started the way `make spy` starts it.

# A test-only schema with every array form and primitive, compiled by lcm-gen
# too, so the spy's fingerprints and decoder are checked against LCM's own
# code beyond what the catalogue happens to use.
file(GLOB spy_test_lcm_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/spy_types/*.lcm)
set(spy_test_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/spy_types_cpp)
ardop_lcm_cpp(spy_test_types_cpp PACKAGE spytest OUTPUT_DIR ${spy_test_gen_dir}
  FILES ${spy_test_lcm_files})

ardop_gtest(test_spy_codec LABEL tools
  SOURCES test_spy_codec.cpp
  LIBS ardop_spy_codec ardop_lcmtypes_samples)
add_dependencies(test_spy_codec spy_test_types_cpp)
target_include_directories(test_spy_codec PRIVATE ${spy_test_gen_dir})
target_compile_definitions(test_spy_codec PRIVATE
  SPY_TEST_TYPES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/spy_types")

ardop_gtest(test_spy_table LABEL tools
  SOURCES test_spy_table.cpp
  LIBS ardop_spy_codec)

ardop_script_test(test_ardop_spy LABEL tools TIMEOUT 60
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_ardop_spy.sh)
ardop_script_test(test_lcm_spy_gui LABEL tools TIMEOUT 300
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_lcm_spy_gui.sh)
