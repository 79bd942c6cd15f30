# ardop-board-sim: the real firmware (build/firmware/*.elf) under simavr behind a
# pseudo-terminal, for the controller's multi-process tests and ardop-sim --firmware.
if(TARGET ardop_fw_sim)
  add_executable(ardop-board-sim board_sim_main.cpp)
  target_link_libraries(ardop-board-sim PRIVATE ardop_fw_sim ardop_runtime Threads::Threads)
endif()
