# The whole stack on the simulated robot (ardop-launch sim). The simulator
# impersonates the hardware: it opens a pseudo-terminal that speaks the
# firmware protocol (it writes the pty path into ${run_dir}/servo.pty) and publishes the
# Kinect's channels, so the controller and vision run unchanged.
# The arguments follow the simulator and controller issues (--pty-link, --port);
# processes not built yet make ardop-launch stop with their name (use --only).
description: Simulator, controller, vision and motion, recorded into logs/.
processes:
  - name: sim
    binary: ardop-sim
    # The pick-and-place scene (section 3.2), so ardop-pick-place runs against this stack.
    # --compress (lossless PNG depth, JPEG colour: ~3 MB/s instead of ~46 MB/s raw at
    # 30 Hz): raw, ardop-vision's socket overflowed while it mapped a frame (1 cm map)
    # and lost colour frames, so frames went without detections.
    args: [--pty-link, "${run_dir}/servo.pty", --scene, "${source_dir}/config/scenes/pick_and_place.yaml", --compress]
    restart: never          # the world: without it nothing else means anything
    ready: "file:${run_dir}/servo.pty"
  - name: controller
    binary: ardop-controller
    # --trace: every serial frame, tick and input on ARDOP_CONTROLLER_TRACE, so the
    # recorded log replays through the controller core (ardop-replay LOG --core controller).
    args: [--port, "@file:${run_dir}/servo.pty", --trace]   # the pty path the simulator wrote
    # Never restarted blindly: an operator restarts it and it comes back disarmed.
    restart: manual
    ready: heartbeat
  - name: vision
    binary: ardop-vision
    restart: on-failure
  - name: motion
    binary: ardop-motion
    restart: on-failure
  - name: view
    binary: ardop-view
    restart: on-failure
    optional: true          # the browser view is a convenience
