# ARDOP robot description: the single source of every dimension, limit and
# calibration of the robot. Every process, the simulator and the firmware's
# generated limits header read this file through services/description; no
# other file repeats a number from it.
#
# Units: SI throughout (m, rad, s, kg, N·m) except where a key names its unit
# (`_us` microseconds of servo pulse, `_kgcm` kilogram-centimetres as in the
# paper). Source: ../shared/ardop-paper.md (Harithas & Mekali), section 2.
#
# Base frame of the whole stack: the neck base frame O_H0 of the paper, at the
# pan servo on top of the 46 cm neck; x forward, y to the robot's left, z up.
format_version: 1

lengths:
  # L0 (shoulder: the S0 horn down to the S1 axis, along the first DH z axis) is
  # not given in the paper. The S0 servo turns a U bracket (3 mm sheet) that holds
  # the two S1 servos standing in it; their shafts sit about 4 cm below the
  # bracket's plate (a 40 mm servo body, shaft near its top) plus the S0 horn and
  # bearing (about 1.5 cm): 6 cm, the axis spacing of the aluminium servo brackets
  # such arms are built from, about one servo body (Fig. 6b). The reach study
  # (docs/workspace.md) shows the paper's tasks are insensitive to +-1 cm of it.
  L0: 0.06
  L1: 0.20          # upper arm, S1 to S2 (paper section 2.3, chosen optimum)
  L2: 0.22          # forearm, S2 to wrist centre
  l_eef: 0.08       # wrist centre to end-effector frame (gripper)
  L_H0: 0.05        # head DH d of the pan joint (Table 1b)
  L_H1: 0.034       # head DH r of the tilt joint (Table 1b)
  neck: 0.46        # neck length; the shoulders sit at its foot (section 2.1)
  shoulder_half_span: 0.38   # shoulder S0 axis from the sagittal plane (76/2 cm, section 2.4.1)

# DH table of one arm (paper Table 1a) in the paper's convention
# H = Rz(theta) Tz(d) Tx(r) Rx(alpha), theta = q + theta_offset.
# Any number in this file may be written as an expression of numbers, `pi`
# and the length names above with + - * / (e.g. -pi/2, -L0, 2000/pi, -neck - 0.3).
arm_dh:
  #  theta_offset  alpha    r     d
  - [0,            -pi/2,   0,    -L0]
  - [pi/2,         0,       L1,   0]
  - [-pi/2,        -pi/2,   0,    0]
  - [0,            pi/2,    0,    L2]
  - [0,            -pi/2,   0,    0]
  - [0,            0,       0,    l_eef]

# DH table of the pan-tilt head (paper Table 1b); frame H2 is the camera body.
head_dh:
  - [0,            pi/2,    0,    L_H0]
  - [0,            0,       L_H1, 0]

# Arm base frames O_A0 in the base frame: pure translations (section 2.4.1),
# left at +y, right at -y, both `neck` below the neck base.
arms:
  left:  {side: 1}
  right: {side: -1}

# Camera optical frame (z along the view, x right, y down) in DH frame H2.
# At pan = tilt = 0, H2 has x forward, y up, z right (derived in
# docs/architecture.md), so the optical axes are x_opt = z2, y_opt = -y2, z_opt = x2.
camera_optical_in_h2:
  - [0, 0, 1]
  - [0, -1, 0]
  - [1, 0, 0]

# Joint limits. Position in rad (the theta of the DH tables, offsets excluded),
# velocity in rad/s, acceleration in rad/s^2, jerk in rad/s^3 (full acceleration
# in 0.2 s: gentle on the hobby servos' plastic gears). Grippers: servo angle,
# 0 = closed.
#
# Where each servo's 180 degrees sit (the paper gives only the 180 degree servos;
# the reach study in docs/workspace.md, ardop-workspace, chose them). At q = 0 the
# arm hangs straight down; S0 turns it about the vertical (q0 > 0 towards +y),
# S1 swings it forward for q1 < 0 and back for q1 > 0, S2 bends the forearm the
# same way as S1 for q2 < 0 and back under the upper arm (the human way, forearm
# down when the upper arm is forward) for q2 > 0.
#  - S0, S3, S4, S5: centred, [-pi/2, pi/2]. S0 yaws the arm 90 degrees inwards
#    and outwards; the table tasks lie well within it. S3 and S5 roll (90 degrees
#    each way, with the other joints' second branch, covers every roll of the
#    symmetric gripper), S4 bends the wrist 90 degrees either way, the most a
#    wrist bracket allows.
#  - S1: [-5pi/6, pi/6], 150 degrees forward (to 60 degrees above the horizontal)
#    and 30 degrees back. Centred, half of it swung the arm backwards, behind the
#    robot, where none of the paper's tasks are; the forward reach over the table
#    and up to the handover stand needs the upper arm forward and above the
#    horizontal, with the forearm coming down to the table.
#  - S2: [-pi/6, 5pi/6], from 30 degrees over-straight to 150 degrees folded
#    under: an elbow that folds one way, as the bracket of Fig. 6b allows. Centred,
#    the elbow could fold only 90 degrees and the arm never reached the near half
#    of the table (the reachable band on the table was 12 cm wide, see
#    docs/workspace.md); folded to 150 degrees it reaches from beside the body
#    out to full stretch.
#  The rest pose (hanging, q = 0) lies 30 degrees inside the S1 and S2 ranges, so
#  the servos never rest against an end. The right arm is the mirror image: the
#  mirror negates q0, q3 and q5 (all centred) and keeps q1, q2, q4, so its ranges
#  are the same; only the pulse direction differs (servo zero_us below).
joint_defaults:
  position: [-pi/2, pi/2]
  velocity: 2.0
  acceleration: 8.0
  jerk: 40.0

# Servo calibration defaults: pulse = zero_us + direction * us_per_rad * q,
# clamped to [min_us, max_us]. 500–2500 us spans 180 degrees. The S1 and S2
# servos sit off-centre (ranges above): their zero_us puts the ends of the joint
# range on 500 and 2500 us (1500 +- 2000/3 us is 60 degrees off the middle).
servo_defaults:
  us_per_rad: 2000/pi
  zero_us: 1500
  direction: 1
  min_us: 500
  max_us: 2500

# The 16 servo channels of the Arduino Mega, in channel order. The two S1
# motors of each arm (paper section 2.3) are mounted so that one signal drives
# both through a Y lead: one channel per joint. Per-joint keys override the
# defaults above.
joints:
  - {name: left_s0,   channel: 0}
  - {name: left_s1,   channel: 1, stall_torque_motors: 2, position: [-5*pi/6, pi/6], zero_us: 1500 + 2000/3}
  - {name: left_s2,   channel: 2, position: [-pi/6, 5*pi/6], zero_us: 1500 - 2000/3}
  - {name: left_s3,   channel: 3}
  - {name: left_s4,   channel: 4}
  - {name: left_s5,   channel: 5}
  - {name: left_grip, channel: 6, position: [0.0, 1.2]}
  - {name: right_s0,  channel: 7, direction: -1}
  - {name: right_s1,  channel: 8, direction: -1, stall_torque_motors: 2, position: [-5*pi/6, pi/6], zero_us: 1500 - 2000/3}
  - {name: right_s2,  channel: 9, direction: -1, position: [-pi/6, 5*pi/6], zero_us: 1500 + 2000/3}
  - {name: right_s3,  channel: 10, direction: -1}
  - {name: right_s4,  channel: 11, direction: -1}
  - {name: right_s5,  channel: 12, direction: -1}
  - {name: right_grip, channel: 13, position: [0.0, 1.2]}
  - {name: head_pan,  channel: 14}
  # Tilt: the Kinect (vertical half field of view 24.6 deg) must see the table
  # in front of the arms, 0.73 m below it at x = 0.25-0.30 m (70 deg down): at
  # -pi/3 the view spans 35-85 deg down. Further down it would look at the
  # shoulder bar; up to pi/4 it sees a person standing in front of the robot.
  - {name: head_tilt, channel: 15, position: [-pi/3, pi/4]}

# Collision shapes for the motion planner (services/motion/planning). The arm
# capsules run along the DH frame origins of the arm; this section adds their
# radii and the fixed body parts. The radii cover the servo bodies and brackets
# on the 12 cm wide, 3 mm sheet links of the paper (section 2.3) seen from the
# side; the gripper capsule runs from the wrist centre to gripper_extension
# beyond the end-effector frame (the fingertips).
collision:
  shoulder_radius: 0.035     # S0 bracket, O_A0 to DH origin 1 (L0)
  upper_arm_radius: 0.035    # DH origin 1 to 2 (L1)
  forearm_radius: 0.03       # DH origin 3 to the wrist centre (L2)
  gripper_radius: 0.035      # wrist centre to the fingertips
  gripper_extension: 0.02    # fingertips beyond the end-effector frame
  # Fixed body parts in the base frame: axis-aligned boxes (centre, full size) and capsules.
  body_boxes:
    # The upper base (computer, drivers, power) between the arms, its top 14 cm below
    # the shoulders so the raised upper arms can swing in over it.
    - {name: upper_base, center: [-0.02, 0, -neck - 0.34], size: [0.26, 2*shoulder_half_span - 0.2, 0.40]}
    # The shoulder bar carrying both S0 brackets at the foot of the neck.
    - {name: shoulder_bar, center: [0, 0, -neck], size: [0.08, 2*shoulder_half_span - 0.16, 0.03]}
  body_capsules:
    - {name: neck, a: [0, 0, -neck], b: [0, 0, 0], radius: 0.025}
  # The Kinect on the pan-tilt head, in DH frame H2 (x forward, y up, z right at
  # pan = tilt = 0): 28 cm wide, 7 cm deep, 6 cm tall.
  head_box: {name: kinect, center: [0, 0, 0], size: [0.07, 0.06, 0.28]}

# Masses and torques (paper section 2.3).
dynamics:
  servo_mass: 0.064            # kg, every servo (m)
  link_mass_per_length: 0.972  # kg/m, K of eq. 3 (9.72e-3 kg/cm)
  payload_mass: 0.2            # kg, including the end-effector (m_p)
  stall_torque_kgcm: 35        # per motor; S1 has two (stall_torque_motors)
  efficiency: 0.7              # eta
  worst_case_factor: 1.75      # torque margin of the worst-case analysis
  # The paper names no servo speed. 0.17 s per 60 degrees at no load is the
  # datasheet speed of the common 35 kg·cm hobby servos at 6-7 V; the simulator
  # moves every servo at most this fast (the trajectory limits above stay well below).
  servo_no_load_speed: pi/3/0.17   # rad/s
  # A hobby servo's controller drives at full speed until close to its target,
  # then proportionally: speed = gain x error. 30/s puts the proportional band at
  # about 12 degrees, the few-degree settling of such servos under load.
  servo_position_gain: 30          # 1/s
  # The paper does not weigh the Kinect on the pan-tilt head; a Kinect v1 without
  # its stand weighs about 0.44 kg (the head servos carry it in the simulator).
  kinect_mass: 0.44                # kg

# The parallel gripper (paper Fig. 5: a servo opening two fingers), for the
# simulator. The paper gives no dimensions; these fit its objects: fully open
# (the gripper joint's upper position limit) the fingers stand 9 cm apart, enough
# for the 7 cm O token and the 6 cm ball; 0 = closed. The finger pads are centred
# on the end-effector frame origin (the grasp point) and reach gripper_extension
# beyond it; the fingers move along the end-effector frame's y axis.
gripper:
  mass: 0.1               # kg, servo (64 g) and fingers; counts towards payload_mass
  open_gap: 0.09          # m between the finger pads at the upper position limit
  finger_length: 0.06     # m along the approach axis
  finger_width: 0.03      # m
  finger_thickness: 0.01  # m
  horn_radius: 0.02       # m, servo horn to finger: finger force = torque / radius

# Kinect v1 colour and depth (registered), 640x480. Intrinsics are the
# well-known factory values; the real robot's calibration replaces them.
camera:
  width: 640
  height: 480
  fx: 525.0
  fy: 525.0
  cx: 319.5
  cy: 239.5
  distortion: [0, 0, 0, 0, 0]   # plumb_bob k1 k2 p1 p2 k3
  depth_min: 0.5                # m
  depth_max: 4.5                # m
  rate: 30                      # Hz

# Serial link to the Arduino Mega.
serial:
  baud: 1000000
  link_watchdog: 0.1     # s without a valid frame before the board reacts
  servo_period: 0.02     # s, 50 Hz servo frame
