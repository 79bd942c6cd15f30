# Firmware tests: the codec and board logic on the host, the generated limits header
# against the description, and the real .elf under simavr.
ardop_gtest(test_fw_protocol LABEL firmware
  SOURCES test_protocol.cpp
  LIBS ardop_protocol)
ardop_gtest(test_fw_board_logic LABEL firmware
  SOURCES test_board_logic.cpp
  LIBS ardop_fw_logic ardop_fw_limits)
ardop_gtest(test_fw_limits_header LABEL firmware
  SOURCES test_limits_header.cpp
  LIBS ardop_description ardop_fw_limits)
if(TARGET ardop_fw_sim)
  ardop_gtest(test_fw_sim LABEL firmware
    SOURCES test_sim_firmware.cpp
    LIBS ardop_fw_sim ardop_protocol ardop_fw_limits ardop_fw_board Threads::Threads)
endif()
if(ARDOP_FUZZER)
  # A brief libFuzzer run (15 s); the ten-minute run is `cmake --build build --target
  # fuzz_protocol_decoder_long`.
  ardop_script_test(fuzz_protocol_decoder_brief LABEL firmware TIMEOUT 120
    COMMAND ${ARDOP_FUZZER} -max_total_time=15 -max_len=512 -seed=1)
endif()
if(TARGET ardop_fw_sim)
  ardop_gtest(test_fw_sim_load LABEL firmware
    SOURCES test_sim_load.cpp
    LIBS ardop_fw_sim ardop_protocol ardop_fw_limits ardop_fw_board)
endif()
