# The whole stack on the simulated robot (ardop-launch sim). The simulator
# impersonates the hardware: it opens a pseudo-terminal that speaks the
# firmware protocol (its path in ${run_dir}/servo.pty) and publishes the
# Kinect's channels, so the controller and vision run unchanged.
# The arguments follow the simulator and controller issues (--pty-link, --port);
# processes not built yet make ardop-launch stop with their name (use --only).
description: Simulator, controller, vision and motion, recorded into logs/.
processes:
  - name: sim
    binary: ardop-sim
    args: [--pty-link, "${run_dir}/servo.pty"]
    restart: never          # the world: without it nothing else means anything
    ready: "file:${run_dir}/servo.pty"
  - name: controller
    binary: ardop-controller
    args: [--port, "${run_dir}/servo.pty"]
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
