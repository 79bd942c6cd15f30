# The LCM message catalogue (package ardop): C++ headers for the processes and a
# Java jar so lcm-spy and the log player decode every channel.
file(GLOB ARDOP_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(ARDOP_LCM_FILES ${ARDOP_LCM_FILES} PARENT_SCOPE)
set(gen_cpp_dir ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(gen_java_dir ${CMAKE_CURRENT_BINARY_DIR}/java)

ardop_lcm_cpp(ardop_lcmtypes_cpp PACKAGE ardop OUTPUT_DIR ${gen_cpp_dir} FILES ${ARDOP_LCM_FILES})

add_library(ardop_lcmtypes INTERFACE)
add_dependencies(ardop_lcmtypes ardop_lcmtypes_cpp)
target_include_directories(ardop_lcmtypes INTERFACE ${gen_cpp_dir})
target_link_libraries(ardop_lcmtypes INTERFACE PkgConfig::LCM)

# Java classes for lcm-spy: build/ardop_lcmtypes.jar.
set(LCM_JAR /usr/share/java/lcm.jar CACHE FILEPATH "The system lcm.jar")
find_program(JAVAC javac)
find_program(JAR jar)
if(JAVAC AND JAR AND EXISTS ${LCM_JAR})
  set(ARDOP_LCMTYPES_JAR ${CMAKE_BINARY_DIR}/ardop_lcmtypes.jar)
  add_custom_command(
    OUTPUT ${ARDOP_LCMTYPES_JAR}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen_java_dir}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_java_dir}/src ${gen_java_dir}/classes
    COMMAND lcm-gen -j --jpath ${gen_java_dir}/src ${ARDOP_LCM_FILES}
    COMMAND sh -c "${JAVAC} --release 8 -nowarn -cp ${LCM_JAR} -d ${gen_java_dir}/classes ${gen_java_dir}/src/ardop/*.java"
    COMMAND ${JAR} cf ${ARDOP_LCMTYPES_JAR} -C ${gen_java_dir}/classes .
    DEPENDS ${ARDOP_LCM_FILES}
    COMMENT "lcm-gen -j + javac: ardop_lcmtypes.jar for lcm-spy")
  add_custom_target(ardop_lcmtypes_jar ALL DEPENDS ${ARDOP_LCMTYPES_JAR})
else()
  message(WARNING "javac/jar or ${LCM_JAR} not found: no jar for lcm-spy (run make deps)")
endif()
