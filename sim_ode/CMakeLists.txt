# sim_ode/: the ODE simulator that impersonates the hardware (ardop-sim).
#   ardop_sim_physics  the world: robot from the description, servos, objects, grasp (ODE)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

add_library(ardop_sim_physics physics/src/world.cpp)
target_include_directories(ardop_sim_physics PUBLIC physics/include)
target_link_libraries(ardop_sim_physics PUBLIC ardop_description Eigen3::Eigen
  PRIVATE ardop_kinematics PkgConfig::ODE)
