# ARDOP stack: one CMake project for every host process, library and test, plus the
# AVR firmware as an external cross build. The top-level Makefile drives this.
cmake_minimum_required(VERSION 3.22)
project(ardop LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra -Wshadow)

# ccache, when installed, makes rebuilds and parallel work trees cheap.
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(ARDOP_CONFIG_DIR ${CMAKE_SOURCE_DIR}/config)
set(ARDOP_ROBOT_DESCRIPTION ${ARDOP_CONFIG_DIR}/ardop.yaml)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

enable_testing()
include(cmake/ArdopTest.cmake)

add_subdirectory(lcmtypes)
add_subdirectory(services)
add_subdirectory(firmware)
add_subdirectory(controller)
add_subdirectory(vision)
add_subdirectory(sim_ode)
add_subdirectory(viewer)
add_subdirectory(tools)
add_subdirectory(tests)

include(cmake/ArdopInstall.cmake)
