# Multi-process tests of the bus and the process conventions, each on an
# isolated bus it creates itself (tools/netns-run or its own namespaces).
add_executable(bus_probe bus_probe.cpp)
target_link_libraries(bus_probe PRIVATE ardop_runtime)
set_target_properties(bus_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

ardop_script_test(process_conventions LABEL integration
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_process_conventions.sh)
ardop_script_test(lan_ttl1_two_hosts LABEL integration
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_lan_two_hosts.sh)
ardop_script_test(launch_profiles LABEL integration
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_launch.sh)

add_executable(request_flood request_flood.cpp)
target_link_libraries(request_flood PRIVATE ardop_runtime)
set_target_properties(request_flood PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
ardop_script_test(request_accounting LABEL integration
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_request_accounting.sh)
