# Settings of the perception process ardop-vision (vision/): the occupancy map,
# the self-filter, the depth noise model and the detectors. The robot itself
# (camera intrinsics, head kinematics, collision shapes) comes from ardop.yaml;
# this file holds only what the paper leaves to the perception software and the
# sizes and colours of the experiment objects (sections 3.1-3.3). Loaded by
# vision/core (vision_config.cpp): every key is required, unknown keys are
# errors, so a typo stops the process at start-up instead of being ignored.
# Units: m, s, probabilities 0..1; colours are OpenCV HSV (H 0..179, S and V 0..255).
format_version: 1

map:
  resolution: 0.01          # m, leaf size; 1 cm resolves the 3 cm ball and token edges
  max_range: 1.5            # m from the camera; the table and both arms' reach lie within it.
                            # Farther readings clear free space up to this range, add no obstacle.
  # Workspace box in the base frame: everything the arms reach (shoulders at
  # z = -0.46, y = +-0.38, reach ~0.5 m) and the table in front of the robot.
  # Readings whose voxel lies outside are not inserted.
  bounds_min: [-0.40, -1.00, -1.30]
  bounds_max: [1.40, 1.00, 0.30]
  prob_hit: 0.7             # OctoMap's defaults (Hornung et al. 2013), tuned for Kinect-class sensors
  prob_miss: 0.4
  # Free space is clamped at 0.2 (log-odds -1.39) instead of OctoMap's 0.1192
  # (-2.0): an obstacle put into space seen free then needs 2 consecutive
  # frames to be occupied instead of 3, so it reaches the map and the planner
  # within issue 11's 200 ms (bench_vision_obstacle), while one frame's noise
  # (a single stray hit) still leaves free space free.
  clamping_min: 0.2
  clamping_max: 0.971
  # false: rays stop at the first voxel another ray of the same frame already
  # cleared (agreement with OctoMap's own insert measured in bench_vision);
  # true: every ray is traversed to the camera, exactly like insertPointCloud.
  exact_rays: false
  publish_period: 1.0       # s, ARDOP_OCTOMAP at least this often
  min_change_interval: 0.03 # s, and on change at most this often: every Kinect frame (30 Hz)
                            # that changed it, so a new obstacle is not held back

# Where the head looks for the table-top experiments (sections 3.1 and 3.2):
# the experiment programs and the simulator tests point it here. The paper
# gives no pose. Pan 0 keeps the view symmetric about the robot's middle, so
# the ball (y = +0.36) and the cup (y = -0.36) of pick_and_place.yaml at
# x = 0.28 are both in view (columns ~70 and ~575 of 640), and the strip of
# localization.yaml (x 0.30-0.60) lies in the middle. Tilt -1.0 rad (57
# degrees down, 0.047 rad inside the head_tilt limit -pi/3 of ardop.yaml, so
# the servo never rests against its end) spans 33-82 degrees down: at the
# table (0.78 m below the camera) from x = 0.13 m to 1.2 m; the objects at
# x = 0.28 m sit at rows ~360-400 of 480, with the arms (hanging at x ~ 0)
# out of view. Checked with the simulator's camera by tests/vision
# (test_vision_sim.sh). The Tic-Tac-Toe board (y 0.18-0.60) needs the head
# panned towards it: that pose belongs to the Tic-Tac-Toe experiment.
table_view:
  pan: 0.0                  # rad
  tilt: -1.0                # rad

self_filter:
  # Added to every collision shape of the description before removing depth
  # points: covers the Kinect's depth noise at 1 m and cables on the arms, and
  # the open gripper: its palm and fingers reach open_gap/2 + finger_thickness
  # = 5.5 cm from the gripper axis, 2 cm beyond the 3.5 cm gripper capsule (at
  # 2 cm padding the fingers left voxels that the planner then avoided, and a
  # pick-and-place trial found no path next to its own hand).
  padding: 0.04             # m
  # The head and arm joints at an image's time are interpolated between the two
  # joint states around it; samples farther apart than this are not trusted.
  max_joint_state_gap: 0.1  # s
  # A frame waits at most this long for the joint state after it to arrive.
  max_wait: 0.2             # s
  # Frames are mapped only while ardop-controller reports the servos armed
  # (ARDOP_CONTROLLER_STATUS), and from this long after they were armed:
  # unpowered servos hang limp away from the controller's estimate (the limp
  # head 1.56 rad off it in the simulator), and once powered they reach the
  # commanded angles within ~0.3 s (1.6 rad at the servos' 6.2 rad/s no-load
  # speed). Before: the table seen by the drooping head, mapped with the
  # estimate's pose, left ~24,000 voxels 60 cm above the table.
  armed_settle: 0.5         # s

# Kinect v1 depth noise (Khoshelham & Elberink 2012): sigma_z = k * z^2, with a
# lateral sigma of a fraction of a pixel. Used for the covariance of every detection.
depth_noise:
  sigma_z_per_m2: 0.0015    # m/m^2: 1.5 mm at 1 m
  sigma_pixel: 0.5          # px

detection:
  min_area_px: 40           # smaller colour blobs are noise (a 3 cm token at 1.5 m is ~200 px)
  max_depth_rejection: 0.05 # m, blob pixels farther than this from the blob's median depth are background
  # The ball, cup and strip colours are those of config/scenes/*.yaml (the world
  # the simulator renders; the robot's own objects must be painted to match):
  # ball [220,60,40] (H 3 S 209), cup [40,90,200] (H 110-111 S 204), strip
  # [25,25,112] (H 120 S 196-200). The simulator's headlight shading keeps H and
  # S (to a unit) and scales V by 0.35..1, so V floors sit below 0.35 x the
  # colour's V. Neighbours they must not catch: the O token (H 0: ball from H 2),
  # the X token (H 115: cup to H 112, strip from H 118), the table [150,111,71]
  # (H 15 S 132-134: S floor 150), the simulator's background (H 120 S 36).
  # tests/vision/test_scene_colours.cpp checks every scene colour at every shade.
  # Where hues are shared by design (ball and O, cup and X), shape tells them
  # apart: a ball or cup blob must stand out of the table (detectors.cpp).
  ball:   {radius: 0.03,  hsv_min: [2, 150, 40],   hsv_max: [10, 255, 255]}     # red-orange, section 3.2
  # The cup's radius is its outer one; its wall (3 mm, a plastic cup's, as the
  # simulator's kCupWall_m) puts the inner face seen beyond the axis that much closer.
  cup:    {radius: 0.035, wall: 0.003, hsv_min: [105, 150, 50], hsv_max: [112, 255, 255]}    # blue, section 3.2
  # The Tic-Tac-Toe colours are those of config/scenes/tictactoe.yaml (the world
  # the simulator renders): board [245,245,240] (H 30 S 5), O [200,30,30] (H 0
  # S 217), X [30,60,200] (H 115 S 217); the simulator's headlight shading keeps
  # H and S and scales V by 0.35..1. The board's V floor (200) keeps out the
  # aluminium arms ([185,188,192], V <= 192) and is met by the sheet seen from
  # the head (V 210-235 at the view's incidence). X shares its hue with the
  # scenes' cup, and O with their ball: shape and place tell them apart (a token
  # counts for the board only when it lies on the sheet).
  board:  {width: 0.297, length: 0.42, cell_width: 0.09, cell_length: 0.13,
           hsv_min: [0, 0, 200], hsv_max: [179, 40, 255]}                       # white A3 sheet, section 3.3
  token_o: {radius: 0.035, hsv_min: [0, 150, 60], hsv_max: [1, 255, 255]}       # red discs (H 0; the ball is H 2-4), section 3.3
  token_x: {side: 0.03,   hsv_min: [113, 150, 60], hsv_max: [117, 255, 255]}    # blue squares (H 115: between the cup and the strip), section 3.3
  # The strip of section 3.1 is card (the paper gives no size; 2 mm is the
  # thickness of config/scenes/localization.yaml's strip and of the bench's):
  # its side faces towards the camera have its colour, so the outline's near
  # edges are the card's bottom edges; the corners are corrected by this
  # thickness (0 for paper). Measured 4.5 mm too wide at 0.8 m uncorrected.
  strip:  {thickness: 0.002, hsv_min: [118, 150, 25], hsv_max: [123, 255, 255]} # navy card strip, section 3.1
  # Further colour classes by name, reported as class "blob:<name>".
  blobs:
    - {name: yellow, hsv_min: [22, 150, 80], hsv_max: [35, 255, 255]}
  # Optional learned detector (OpenCV DNN): empty model = off. For the paper's
  # YOLOv3 set model to yolov3.weights, model_config to yolov3.cfg and classes
  # to coco.names (one name per line).
  yolo: {model: "", model_config: "", classes: "", input_size: 416, confidence: 0.5, nms: 0.4}
