# ardop_experiment_logic: the experiments' pure logic (which processes a
# simulated stack runs, judging an execution from the controller's status,
# combining detections, comparing true joints with a plan). No I/O.
add_library(ardop_experiment_logic src/experiment_logic.cpp)
target_include_directories(ardop_experiment_logic PUBLIC include)
target_link_libraries(ardop_experiment_logic PUBLIC ardop_lcmtypes Eigen3::Eigen)

# ardop_experiment: the experiment programs' bus calls (Session) and the
# simulated stack they start with --sim (SimStack), and the preamble their
# mains share (ExperimentProgram). See session.hpp, experiment_program.hpp.
add_library(ardop_experiment src/session.cpp src/sim_stack.cpp src/experiment_program.cpp)
target_include_directories(ardop_experiment PUBLIC include)
target_link_libraries(ardop_experiment PUBLIC ardop_experiment_logic ardop_runtime)
target_compile_definitions(ardop_experiment PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
