# `make install` (PREFIX, DESTDIR) and `make package` (a .deb through CPack) for
# the robot laptop: every bus process (build/bin/ardop-*), the robot
# description and tunables (config/), the message catalogue (.lcm and the
# generated C++ headers), the firmware images, the controller's systemd unit
# and the udev rule that names the servo board /dev/ardop-servo.
include(GNUInstallDirs)
set(ARDOP_INSTALL_DATA ${CMAKE_INSTALL_DATADIR}/ardop)

install(DIRECTORY ${CMAKE_BINARY_DIR}/bin/ DESTINATION ${CMAKE_INSTALL_BINDIR}
  USE_SOURCE_PERMISSIONS FILES_MATCHING PATTERN "ardop-*")
install(DIRECTORY ${CMAKE_SOURCE_DIR}/config/ DESTINATION ${ARDOP_INSTALL_DATA}/config)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/lcmtypes/ DESTINATION ${ARDOP_INSTALL_DATA}/lcmtypes
  FILES_MATCHING PATTERN "*.lcm")
install(DIRECTORY ${CMAKE_BINARY_DIR}/lcmtypes/cpp/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  FILES_MATCHING PATTERN "*.hpp")
install(FILES ${CMAKE_SOURCE_DIR}/firmware/PROTOCOL.md DESTINATION ${ARDOP_INSTALL_DATA}/firmware)
install(DIRECTORY ${CMAKE_BINARY_DIR}/firmware/ DESTINATION ${ARDOP_INSTALL_DATA}/firmware
  FILES_MATCHING PATTERN "ardop_firmware.elf" PATTERN "ardop_firmware.hex"
  PATTERN "CMakeFiles" EXCLUDE PATTERN "generated*" EXCLUDE PATTERN "fuzz*" EXCLUDE)

# The unit names the installed paths, so it is generated for this prefix.
set(ARDOP_INSTALLED_BIN ${CMAKE_INSTALL_FULL_BINDIR})
set(ARDOP_INSTALLED_CONFIG ${CMAKE_INSTALL_FULL_DATADIR}/ardop/config)
configure_file(${CMAKE_SOURCE_DIR}/tools/systemd/ardop-controller.service.in
  ${CMAKE_BINARY_DIR}/ardop-controller.service @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/ardop-controller.service DESTINATION lib/systemd/system)
install(FILES ${CMAKE_SOURCE_DIR}/tools/udev/99-ardop-servo.rules
  ${CMAKE_SOURCE_DIR}/tools/udev/99-ardop-kinect.rules DESTINATION lib/udev/rules.d)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ardop)
set(CPACK_PACKAGE_VERSION 0.1.0)
set(CPACK_PACKAGE_CONTACT "ARDOP maintainers <ardop@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "ARDOP humanoid control stack: processes, robot description, firmware")
# The run-time library dependencies come from the binaries (dpkg-shlibdeps).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_OUTPUT_FILE_PREFIX ${CMAKE_BINARY_DIR}/package)
include(CPack)
