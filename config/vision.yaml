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
  clamping_min: 0.1192
  clamping_max: 0.971
  # false: rays stop at the first voxel another ray of the same frame already
  # cleared (agreement with OctoMap's own insert measured in bench_vision);
  # true: every ray is traversed to the camera, exactly like insertPointCloud.
  exact_rays: false
  publish_period: 1.0       # s, ARDOP_OCTOMAP at least this often
  min_change_interval: 0.1  # s, and on change at most this often

self_filter:
  # Added to every collision shape of the description before removing depth
  # points: covers the Kinect's depth noise at 1 m and cables on the arms.
  padding: 0.02             # m
  # The head and arm joints at an image's time are interpolated between the two
  # joint states around it; samples farther apart than this are not trusted.
  max_joint_state_gap: 0.1  # s
  # A frame waits at most this long for the joint state after it to arrive.
  max_wait: 0.2             # s

# Kinect v1 depth noise (Khoshelham & Elberink 2012): sigma_z = k * z^2, with a
# lateral sigma of a fraction of a pixel. Used for the covariance of every detection.
depth_noise:
  sigma_z_per_m2: 0.0015    # m/m^2: 1.5 mm at 1 m
  sigma_pixel: 0.5          # px

detection:
  min_area_px: 40           # smaller colour blobs are noise (a 3 cm token at 1.5 m is ~200 px)
  max_depth_rejection: 0.05 # m, blob pixels farther than this from the blob's median depth are background
  ball:   {radius: 0.03,  hsv_min: [5, 150, 80],   hsv_max: [20, 255, 255]}     # orange, section 3.2
  cup:    {radius: 0.035, hsv_min: [100, 150, 60], hsv_max: [125, 255, 255]}    # blue, section 3.2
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
  token_o: {radius: 0.035, hsv_min: [0, 150, 60], hsv_max: [6, 255, 255]}       # red discs, section 3.3
  token_x: {side: 0.03,   hsv_min: [105, 150, 60], hsv_max: [125, 255, 255]}    # blue squares, section 3.3
  strip:  {hsv_min: [140, 120, 60], hsv_max: [170, 255, 255]}                   # magenta strip, section 3.1
  # Further colour classes by name, reported as class "blob:<name>".
  blobs:
    - {name: yellow, hsv_min: [22, 150, 80], hsv_max: [35, 255, 255]}
  # Optional learned detector (OpenCV DNN): empty model = off. For the paper's
  # YOLOv3 set model to yolov3.weights, model_config to yolov3.cfg and classes
  # to coco.names (one name per line).
  yolo: {model: "", model_config: "", classes: "", input_size: 416, confidence: 0.5, nms: 0.4}
