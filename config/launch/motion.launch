# The motion service alone: IK and planning on the bus.
# name    binary          arguments
motion    ardop-motion
