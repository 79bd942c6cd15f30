# services/motion: the motion service of issue 3. Pure libraries over Eigen
# (no I/O), each in its own folder, and the two programs built on them:
#   ardop_kinematics  forward kinematics, Jacobian, head and camera pose
#   ardop_ik          closed-form IK (all branches) and the damped iterative solver
#   ardop_trajectory  synchronized joint moves, re-timing, sample() (no IK)
#   ardop_planning    collision model, OctoMap obstacles, OMPL RRT-Connect planner,
#                     IK-solved Cartesian lines
#   ardop-ik          command-line FK/IK tool (no LCM)
#   ardop-motion      the LCM process answering IK and planning requests
add_subdirectory(kinematics)
add_subdirectory(ik)
add_subdirectory(trajectory)
add_subdirectory(planning)
add_subdirectory(tool)
add_subdirectory(process)
add_subdirectory(bench)
