# ardop-demo: the showcase task that `make demo` runs (tools/demo.sh).
add_executable(ardop-demo ardop_demo.cpp)
target_link_libraries(ardop-demo PRIVATE ardop_runtime ardop_scene)
target_compile_definitions(ardop-demo PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
