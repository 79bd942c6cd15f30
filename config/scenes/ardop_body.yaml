# Collision shapes of ARDOP's own body for the motion planner
# (services/motion/planning, parse_robot_body). The arm capsules run along the
# DH frame origins computed from config/ardop.yaml; this file only adds their
# radii and the fixed body parts. Numbers may be sums of the description's
# expressions: numbers, pi and its length names (L0 L1 L2 l_eef L_H0 L_H1 neck
# shoulder_half_span) with *, / and unary minus, joined by + and -.
# Units: m. Base frame: the neck base O_H0 (x forward, y left, z up).
#
# The radii cover the servo bodies and brackets on the 12 cm wide, 3 mm sheet
# links of the paper (section 2.3) seen from the side; the gripper capsule runs
# from the wrist centre to 2 cm beyond the end-effector frame (the fingers).
arm:
  shoulder_radius: 0.035     # S0 bracket, O_A0 to DH origin 1 (L0)
  upper_arm_radius: 0.035    # DH origin 1 to 2 (L1)
  forearm_radius: 0.03       # DH origin 3 to the wrist centre (L2)
  gripper_radius: 0.035      # wrist centre to the fingertips
  gripper_extension: 0.02    # fingertips beyond the end-effector frame

# Fixed body parts: axis-aligned boxes (center, full size) and capsules.
body_boxes:
  # The upper base (computer, drivers, power) below the shoulders, between the arms.
  - {name: upper_base, center: [-0.02, 0, -neck - 0.30], size: [0.26, 2*shoulder_half_span - 0.2, 0.40]}
  # The shoulder bar carrying both S0 brackets at the foot of the neck.
  - {name: shoulder_bar, center: [0, 0, -neck], size: [0.08, 2*shoulder_half_span - 0.16, 0.03]}
body_capsules:
  - {name: neck, a: [0, 0, -neck], b: [0, 0, 0], radius: 0.025}

# The Kinect on the pan-tilt head, in DH frame H2 (x forward, y up, z right at
# pan = tilt = 0): 28 cm wide, 7 cm deep, 6 cm tall.
head_box: {center: [0, 0, 0], size: [0.07, 0.06, 0.28]}
