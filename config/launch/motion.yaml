# The motion service alone: IK and planning on the bus (ardop-launch motion).
description: ardop-motion alone (IK and planning requests from a client or a replayed log).
processes:
  - name: motion
    binary: ardop-motion
    restart: on-failure   # stateless between requests: safe to restart
