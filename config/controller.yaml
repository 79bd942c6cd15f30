# ardop-controller tunables (controller/). The robot's limits and calibration
# are in ardop.yaml; these are the controller's own choices where the paper is
# silent, each with its reason. Loaded from the directory of --config.
format_version: 1

# 100 Hz: five commands per 20 ms servo frame, so a new set-point reaches the
# next frame with at most 10 ms of delay; the board takes ~740 commands/s at
# 1 Mbaud, and one tick costs well under 5 % of a core on the laptop.
rate_hz: 100

# A trajectory whose first point is further than this from the commanded
# position is rejected rather than jumped to: 0.05 rad (2.9 deg) is ~64 pulse
# units, more than any tick moves at the velocity limit (0.02 rad at 2 rad/s).
start_tolerance: 0.05          # rad

# Messages whose utime is further than this from the controller's clock are
# stale (a replayed log, a stuck sender, a clock off between hosts).
max_input_age: 0.5             # s

# E-stop and link loss: hold the pose this long (the arm does not drop at once
# while the operator sees what happened), then cut the pulses.
hold_before_disarm: 0.5        # s

# Board status older than this is stale: the link is lost (the issue's 100 ms
# detection goal; equal to the board's own serial.link_watchdog).
status_fresh: 0.1              # s

# Relative slack on the velocity and acceleration checks of incoming
# trajectories (planner rounding; sampled splines touch the limit exactly).
limit_tolerance: 0.05

# The servo supply (the robot's 12 V 60 Ah battery, paper section 2.1; the
# board reads it on ADC0 and reports it in every STATUS). A 12 V lead-acid
# battery at rest below ~11.0 V is nearly empty (~10 % charge), and under
# servo load it sags further toward the servos' brown-out: below this the
# controller refuses to arm, and armed it holds, then disarms (latched fault
# FAULT_LOW_VOLTAGE, cleared by a disarm once the voltage is back). 0 V (the
# servo supply switched off while the board runs from USB) is low too: servos
# would jump to their targets when power returned.
low_voltage: 11.0              # V
# A sag shorter than this while armed (current peaks of a fast move) is only
# shown (status supply_voltage), not a fault.
low_voltage_time: 1.0          # s

# A reply later than this is lost and counted (two periods at 100 Hz; the
# round trip at 1 Mbaud is ~1.5 ms, at 115200 baud ~10 ms).
reply_timeout: 0.02            # s

# Lock-step simulation only (ardop-sim --fast; simulated time waits for the
# controller's SIM_SYNC): a tick waits for the board's reply to its command
# before its SIM_SYNC, so the status is never stale in simulated time however
# starved the process is; this is the longest such wait, in seconds of wall
# time the controller ran. Above the starvation seen on the loaded 2-core VM:
# at load 10-14, with ardop-sim niced below CPU hogs (real-time factor 0.26),
# the simulator's board went unanswered for more than 2 s three times in a
# minute, and the controller faulted on a stale status; below ardop-sim's
# --sync-timeout (10 s), after which the simulator stops a silent run. A dead
# board costs one such wait (board_link.hpp). On the robot (wall clock) the
# tick never waits for the board.
lockstep_reply_wait: 6.0       # s of wall time

# Seconds between attempts to open a lost port.
reconnect_interval: 0.5        # s

# Timer wake-ups run late: by ~30-60 us at the median on the 2-core
# development VM even at SCHED_FIFO, and ~100 us at the 99th percentile on a
# CPU that is not busy (measured, docs/performance.md; a busy one is the
# standby's business, below). The loop wakes this much before each deadline
# and spins the rest (reading the clock), so a wake-up late by less than this
# still starts the tick on time. Costs wake_ahead x rate of a core and more on
# a VM (the CPU goal is 5 % in all). bench_controller --quick, 2026-12-17,
# with the standby: 0.1 ms: jitter p99 2-23 us, CPU 4.4-5.4 %; 0.05 ms: p99
# 60-66 us, CPU 3.1-4.0 % (the lower CPU figures without PAUSE in the spin).
# 0: sleep to the deadline itself.
wake_ahead: 0.00005            # s

# Pin the control loop to this CPU (with SCHED_FIFO), -1: let the scheduler
# choose. Not pinned by default: on the laptop vision runs on both cores.
cpu: -1

# A standby thread of the loop on every other CPU: each sleeps to the same
# wake-up and the first one awake runs the tick (one at a time). On the 2-core
# development VM the hypervisor stops a busy virtual CPU for up to ~10 ms,
# timer interrupts included: a SCHED_FIFO sleeper on the CPU running the load
# woke with a p99 of 500-900 us and a maximum of 5-14 ms, one on the idle CPU
# with a p99 of ~100 us, and the earlier of the two never later than 180 us
# (tools probe, 2026-12-17, docs/performance.md). With this the loop keeps
# time while one core is busy, whichever it is. The loop thread is then pinned
# (to cpu above, or the first CPU) and each standby to its own CPU. Costs one
# extra wake-up per tick per CPU. false: one thread.
wake_on_every_cpu: true
