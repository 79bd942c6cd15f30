# The whole stack on the real robot (ardop-launch robot): the controller on the
# Arduino Mega's serial port (the udev name from tools/, or pass --port by
# hand), the Kinect driver, vision and motion.
description: Controller on the real servo board, Kinect driver, vision and motion.
processes:
  - name: controller
    binary: ardop-controller
    # --trace: the recorded log replays through the controller core (ardop-replay
    # LOG --core controller), so a session on the robot can be re-run offline.
    args: [--port, /dev/ardop-servo, --trace]
    # Never restarted blindly: an operator restarts it and it comes back disarmed.
    restart: manual
    ready: heartbeat
  - name: kinect
    binary: ardop-kinect
    restart: on-failure
    backoff_max_s: 10       # a replugged camera is picked up within 10 s
  - name: vision
    binary: ardop-vision
    restart: on-failure
  - name: motion
    binary: ardop-motion
    restart: on-failure
  - name: view
    binary: ardop-view
    restart: on-failure
    optional: true
