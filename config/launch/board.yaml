# The controller against the real firmware on a simulated board (ardop-launch
# board): ardop-board-sim runs the firmware .elf under simavr behind a
# pseudo-terminal and writes its path into ${run_dir}/servo.pty; the controller
# opens that port. Nothing physical moves: the pulses go to simulated pins.
description: Real firmware under simavr, the controller on its pty, and motion.
processes:
  - name: board
    binary: ardop-board-sim
    args: [--pty-link, "${run_dir}/servo.pty"]
    restart: never          # the board: without it the controller has nothing to drive
    ready: "file:${run_dir}/servo.pty"
  - name: controller
    binary: ardop-controller
    args: [--port, "@file:${run_dir}/servo.pty", --no-realtime]
    # Never restarted blindly: an operator restarts it and it comes back disarmed.
    restart: manual
    ready: heartbeat
  - name: motion
    binary: ardop-motion
    restart: on-failure
