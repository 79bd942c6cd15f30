# CMake helpers of the project: LCM code generation, benchmarks, and tests
# declared uniformly. Every test carries the CTest label of its
# component (lcmtypes, services, controller, vision, sim, firmware, tools,
# integration, replay) so `ctest -L <component>` runs one part.

# ardop_gtest(<name> LABEL <label> SOURCES <files...> [LIBS <targets...>])
function(ardop_gtest name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    ARDOP_ROBOT_DESCRIPTION="${ARDOP_ROBOT_DESCRIPTION}"
    ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS ${ARG_LABEL} TIMEOUT 300)
endfunction()

# ardop_script_test(<name> LABEL <label> COMMAND <cmd...>): a multi-process test
# driven by a shell script; it must create its own isolated bus (tools/netns-run).
function(ardop_script_test name)
  cmake_parse_arguments(ARG "" "LABEL;TIMEOUT" "COMMAND" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_test(NAME ${name} COMMAND ${ARG_COMMAND})
  set_tests_properties(${name} PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "ARDOP_BUILD_DIR=${CMAKE_BINARY_DIR};ARDOP_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endfunction()

# ardop_bench(<name> SOURCES <files...> [LIBS <targets...>]): a benchmark program
# build/bench/bin/bench_<name>; `make bench` runs it as `bench_<name> --out
# build/bench/<name>.json` and it must write its figures there as one flat JSON
# object whose keys name the figure and its unit (e.g. ik_analytic_median_us).
function(ardop_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(bench_${name} ${ARG_SOURCES})
  target_link_libraries(bench_${name} PRIVATE ${ARG_LIBS})
  target_compile_definitions(bench_${name} PRIVATE
    ARDOP_ROBOT_DESCRIPTION="${ARDOP_ROBOT_DESCRIPTION}"
    ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(bench_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench/bin)
endfunction()

# ardop_lcm_cpp(<target> PACKAGE <package> OUTPUT_DIR <dir> FILES <.lcm files...>):
# lcm-gen C++ headers of the given types into <dir>/<package>/, built by <target>.
function(ardop_lcm_cpp target)
  cmake_parse_arguments(ARG "" "PACKAGE;OUTPUT_DIR" "FILES" ${ARGN})
  set(headers "")
  foreach(lcm_file ${ARG_FILES})
    get_filename_component(type_name ${lcm_file} NAME_WE)
    list(APPEND headers ${ARG_OUTPUT_DIR}/${ARG_PACKAGE}/${type_name}.hpp)
  endforeach()
  add_custom_command(
    OUTPUT ${headers}
    COMMAND lcm-gen --cpp --cpp-hpath ${ARG_OUTPUT_DIR} ${ARG_FILES}
    DEPENDS ${ARG_FILES}
    COMMENT "lcm-gen: C++ headers of package ${ARG_PACKAGE}")
  add_custom_target(${target} DEPENDS ${headers})
endfunction()
