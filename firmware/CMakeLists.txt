# firmware/: the ATmega2560 servo firmware and everything the host shares with it.
#   ardop_protocol   the C99 serial codec (host build; the AVR build compiles the same file)
#   ardop_fw_logic   the board logic (limits, slew, watchdog), host build for the tests
#   ardop_gen_limits generates ardop_limits.h from config/ardop.yaml
#   ardop_firmware   avr-gcc build of build/firmware/ardop_firmware.{elf,hex}
#   ardop_fw_sim     simavr harness running the real .elf (tests, bench, simulator)
#   fuzz_protocol_decoder  libFuzzer target (clang only)

set(ARDOP_FW_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(ARDOP_FW_GENERATED_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(ARDOP_FW_LIMITS_HEADER ${ARDOP_FW_GENERATED_DIR}/ardop_limits.h)
set(ARDOP_FIRMWARE_ELF ${CMAKE_CURRENT_BINARY_DIR}/ardop_firmware.elf)
set(ARDOP_FIRMWARE_HEX ${CMAKE_CURRENT_BINARY_DIR}/ardop_firmware.hex)
set(ARDOP_FIRMWARE_ELF ${ARDOP_FIRMWARE_ELF} PARENT_SCOPE)

add_library(ardop_protocol STATIC protocol/src/protocol.c)
target_include_directories(ardop_protocol PUBLIC protocol/include)
set_target_properties(ardop_protocol PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)

add_library(ardop_fw_logic STATIC logic/src/board_logic.c)
target_include_directories(ardop_fw_logic PUBLIC logic/include)
target_link_libraries(ardop_fw_logic PUBLIC ardop_protocol)
set_target_properties(ardop_fw_logic PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)

# Board wiring shared by the AVR drivers and the simavr harness (no register names).
add_library(ardop_fw_board INTERFACE)
target_include_directories(ardop_fw_board INTERFACE board)

add_executable(ardop_gen_limits tools/gen_limits.cpp)
target_link_libraries(ardop_gen_limits PRIVATE ardop_description ardop_protocol ardop_fw_board)

set(ARDOP_FW_AVR_SOURCES
  ${ARDOP_FW_DIR}/avr/main.c
  ${ARDOP_FW_DIR}/avr/servo_timers.c
  ${ARDOP_FW_DIR}/avr/uart.c
  ${ARDOP_FW_DIR}/logic/src/board_logic.c
  ${ARDOP_FW_DIR}/protocol/src/protocol.c)
set(ARDOP_FW_AVR_HEADERS
  ${ARDOP_FW_DIR}/avr/servo_timers.h
  ${ARDOP_FW_DIR}/avr/uart.h
  ${ARDOP_FW_DIR}/board/board_mega2560.h
  ${ARDOP_FW_DIR}/logic/include/ardop/board_logic.h
  ${ARDOP_FW_DIR}/protocol/include/ardop/protocol.h)

# ardop_fw_limits_header(<header> [--baud N]): generates a limits header. The build id
# hashes the description and every firmware source, so the VERSION reply tells which
# firmware a board runs.
function(ardop_fw_limits_header header)
  get_filename_component(dir ${header} DIRECTORY)
  add_custom_command(
    OUTPUT ${header}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${dir}
    COMMAND ardop_gen_limits ${ARGN} ${ARDOP_ROBOT_DESCRIPTION} ${header}
            ${ARDOP_FW_AVR_SOURCES} ${ARDOP_FW_AVR_HEADERS}
    DEPENDS ardop_gen_limits ${ARDOP_ROBOT_DESCRIPTION} ${ARDOP_FW_AVR_SOURCES}
            ${ARDOP_FW_AVR_HEADERS}
    COMMENT "Generating ${header} from ${ARDOP_ROBOT_DESCRIPTION}"
    VERBATIM)
endfunction()

ardop_fw_limits_header(${ARDOP_FW_LIMITS_HEADER})
add_custom_target(ardop_fw_limits_header ALL DEPENDS ${ARDOP_FW_LIMITS_HEADER})
# Host code that includes the generated header (tests, harness) depends on this target.
add_library(ardop_fw_limits INTERFACE)
target_include_directories(ardop_fw_limits INTERFACE ${ARDOP_FW_GENERATED_DIR})
add_dependencies(ardop_fw_limits ardop_fw_limits_header)

find_program(ARDOP_AVR_GCC avr-gcc)
find_program(ARDOP_AVR_OBJCOPY avr-objcopy)
find_program(ARDOP_AVR_SIZE avr-size)

# The MCU and its clock come from the board header, never typed here again.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${ARDOP_FW_DIR}/board/board_mega2560.h)
file(STRINGS ${ARDOP_FW_DIR}/board/board_mega2560.h ARDOP_FW_MCU_LINE
  REGEX "^#define ARDOP_BOARD_MCU \"[a-z0-9]+\"")
string(REGEX REPLACE ".*\"([a-z0-9]+)\".*" "\\1" ARDOP_FW_MCU "${ARDOP_FW_MCU_LINE}")
file(STRINGS ${ARDOP_FW_DIR}/board/board_mega2560.h ARDOP_FW_F_CPU_LINE
  REGEX "^#define ARDOP_BOARD_F_CPU_HZ [0-9]+UL")
string(REGEX REPLACE ".* ([0-9]+UL).*" "\\1" ARDOP_FW_F_CPU "${ARDOP_FW_F_CPU_LINE}")
if(NOT ARDOP_FW_MCU OR NOT ARDOP_FW_F_CPU)
  message(FATAL_ERROR "board_mega2560.h: ARDOP_BOARD_MCU or ARDOP_BOARD_F_CPU_HZ not found")
endif()

# ardop_fw_avr_build(<target> <elf> <hex> <generated include dir> <limits header>)
function(ardop_fw_avr_build target elf hex generated_dir header)
  set(flags
    -mmcu=${ARDOP_FW_MCU} -DF_CPU=${ARDOP_FW_F_CPU} -std=c99 -Os -g -flto
    -Wall -Wextra -Wshadow -Werror
    -ffunction-sections -fdata-sections -Wl,--gc-sections
    -I${ARDOP_FW_DIR}/protocol/include -I${ARDOP_FW_DIR}/logic/include
    -I${ARDOP_FW_DIR}/board -I${ARDOP_FW_DIR}/avr -I${generated_dir})
  add_custom_command(
    OUTPUT ${elf} ${hex}
    COMMAND ${ARDOP_AVR_GCC} ${flags} -o ${elf} ${ARDOP_FW_AVR_SOURCES}
    COMMAND ${ARDOP_AVR_OBJCOPY} -O ihex -R .eeprom ${elf} ${hex}
    COMMAND ${ARDOP_AVR_SIZE} --format=avr --mcu=${ARDOP_FW_MCU} ${elf}
    DEPENDS ${ARDOP_FW_AVR_SOURCES} ${ARDOP_FW_AVR_HEADERS} ${header}
    COMMENT "Building the ATmega2560 firmware ${elf}"
    VERBATIM)
  add_custom_target(${target} DEPENDS ${elf} ${hex})
endfunction()

if(ARDOP_AVR_GCC AND ARDOP_AVR_OBJCOPY AND ARDOP_AVR_SIZE)
  ardop_fw_avr_build(ardop_firmware ${ARDOP_FIRMWARE_ELF} ${ARDOP_FIRMWARE_HEX}
    ${ARDOP_FW_GENERATED_DIR} ${ARDOP_FW_LIMITS_HEADER})
  # Part of the default build (`make`): build/firmware/ardop_firmware.{elf,hex}.
  add_custom_target(ardop_firmware_all ALL DEPENDS ardop_firmware)
  # The same firmware at 115200 baud, for the benchmark's command-rate figure only.
  set(bench_dir ${CMAKE_CURRENT_BINARY_DIR}/generated_115200)
  ardop_fw_limits_header(${bench_dir}/ardop_limits.h --baud 115200)
  ardop_fw_avr_build(ardop_firmware_115200 ${CMAKE_CURRENT_BINARY_DIR}/ardop_firmware_115200.elf
    ${CMAKE_CURRENT_BINARY_DIR}/ardop_firmware_115200.hex ${bench_dir} ${bench_dir}/ardop_limits.h)
  set(ARDOP_HAVE_AVR_FIRMWARE ON PARENT_SCOPE)
else()
  message(WARNING "avr-gcc/avr-objcopy/avr-size not found: the firmware is not built (make deps)")
endif()

pkg_check_modules(SIMAVR IMPORTED_TARGET simavr)
if(SIMAVR_FOUND AND TARGET ardop_firmware AND EXISTS ${ARDOP_FW_DIR}/sim/src/simulated_board.cpp)
  add_library(ardop_fw_sim STATIC sim/src/simulated_board.cpp sim/src/host_link.cpp)
  target_include_directories(ardop_fw_sim PUBLIC sim/include)
  target_link_libraries(ardop_fw_sim PUBLIC ardop_protocol PRIVATE PkgConfig::SIMAVR ardop_fw_board
    Threads::Threads)
  target_compile_definitions(ardop_fw_sim PRIVATE ARDOP_FIRMWARE_ELF="${ARDOP_FIRMWARE_ELF}")
  add_dependencies(ardop_fw_sim ardop_firmware)
  set(ARDOP_HAVE_FW_SIM ON PARENT_SCOPE)
else()
  message(WARNING "simavr (libsimavr-dev, libelf-dev) not found: no firmware simulation")
endif()

# libFuzzer target of the decoder: clang only, with ASan/UBSan, built by a custom
# command so the rest of the tree keeps the default compiler. A short run is a test
# (firmware label); fuzz_protocol_decoder_long runs it for ten minutes.
find_program(ARDOP_CLANG clang)
if(ARDOP_CLANG)
  set(ARDOP_FUZZER ${CMAKE_CURRENT_BINARY_DIR}/protocol_decoder_fuzzer)
  add_custom_command(
    OUTPUT ${ARDOP_FUZZER}
    COMMAND ${ARDOP_CLANG} -std=c99 -g -O1 -Wall -Wextra -Wshadow -Werror
            -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
            -I${ARDOP_FW_DIR}/protocol/include
            ${ARDOP_FW_DIR}/fuzz/fuzz_decoder.c ${ARDOP_FW_DIR}/protocol/src/protocol.c
            -o ${ARDOP_FUZZER}
    DEPENDS ${ARDOP_FW_DIR}/fuzz/fuzz_decoder.c ${ARDOP_FW_DIR}/protocol/src/protocol.c
            ${ARDOP_FW_DIR}/protocol/include/ardop/protocol.h
    COMMENT "Building the protocol decoder fuzzer (clang, libFuzzer)"
    VERBATIM)
  add_custom_target(fuzz_protocol_decoder ALL DEPENDS ${ARDOP_FUZZER})
  set(ARDOP_FUZZER ${ARDOP_FUZZER} PARENT_SCOPE)
  add_custom_target(fuzz_protocol_decoder_long
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/fuzz_corpus
    COMMAND ${ARDOP_FUZZER} -max_total_time=600 -max_len=512 ${CMAKE_CURRENT_BINARY_DIR}/fuzz_corpus
    DEPENDS fuzz_protocol_decoder
    USES_TERMINAL
    COMMENT "Fuzzing the protocol decoder for 10 minutes")
endif()

if(TARGET ardop_fw_sim)
  ardop_bench(firmware SOURCES bench/bench_firmware.cpp
    LIBS ardop_fw_sim ardop_protocol ardop_fw_limits ardop_fw_board)
  target_compile_definitions(bench_firmware PRIVATE
    ARDOP_FIRMWARE_ELF="${ARDOP_FIRMWARE_ELF}"
    ARDOP_FIRMWARE_ELF_115200="${CMAKE_CURRENT_BINARY_DIR}/ardop_firmware_115200.elf")
  add_dependencies(bench_firmware ardop_firmware ardop_firmware_115200)
endif()
