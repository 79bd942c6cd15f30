# The object-localisation experiment of the paper's section 3.1 (Fig. 10): a
# rectangular strip lying on the table in the camera's view; the experiment
# recovers its four corners in 3D and measures its size. Trials move and turn
# it (`center`, `yaw`). The paper gives no size: an A4-long strip of card,
# 29.7 x 5 cm, dark on the light table so its corners are easy to see.
# Schema: services/scene/include/ardop/scene/scene.hpp (base frame, metres).
format_version: 1
name: localization
table:
  top_z: -0.81
  center: [0.42, 0.0]
  size: [0.56, 1.20]
  thickness: 0.03
  colour: [150, 111, 71]
strip:
  center: [0.45, 0.0]
  yaw: 0.3
  size: [0.297, 0.05]
  thickness: 0.002
  colour: [25, 25, 112]
