// The learned detector without a download: the test writes a tiny Darknet
// YOLO (cfg + weights with chosen values: a 4 x 4 grid whose cells fire on
// red, one anchor the size of a cell), OpenCV DNN loads and runs it on frames
// rendered by the simulator's renderer, and localise_boxes() puts the red
// object where it was placed (eq. 18 through the head pose). The decoding of
// both model layouts, the class names, the thresholds and NMS are checked on
// hand-made network outputs; bad model files are refused with the file named.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <fstream>

#include "ardop/motion/kinematics.hpp"
#include "ardop/sim/renderer.hpp"
#include "ardop/vision/box_localisation.hpp"
#include "ardop/vision/learned_detector.hpp"
#include "tiny_yolo.hpp"

namespace {

using namespace ardop;
using namespace ardop::vision;
using ardop::sim::Frame;
using ardop::sim::Renderer;
using ardop::sim::RenderPrimitive;
using ardop::sim::ShapeKind;

const RobotDescription& robot() {
  static const RobotDescription d = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return d;
}

std::string temp_dir() {
  static const std::string dir = [] {
    const std::string d = ::testing::TempDir() + "/learned_" + std::to_string(getpid());
    EXPECT_EQ(std::system(("mkdir -p " + d).c_str()), 0);
    return d;
  }();
  return dir;
}

YoloConfig model_config() {
  return ardop::vision::testing::write_tiny_yolo(temp_dir());
}

struct Scene {
  Eigen::Isometry3d base_from_optical;
  Eigen::Vector3d face_centre;  // m, base frame: centre of the red box's face seen
  Frame frame;
};

// The head looks down at pan 0.2, tilt -0.5; a dark wall 1.5 m along the view
// and, when red_cell >= 0, a red box whose face (0.2 x 0.15 m, 0.8 m away)
// fills the middle of that grid cell (row * 4 + col of the 4 x 4 grid).
Scene render_scene(int red_cell) {
  const CameraDescription& camera = robot().camera;
  Scene s;
  s.base_from_optical = motion::HeadKinematics(robot()).base_from_camera_optical(0.2, -0.5);
  std::vector<RenderPrimitive> primitives;
  RenderPrimitive wall;
  wall.shape = ShapeKind::kBox;
  wall.size = Eigen::Vector3d(6, 6, 0.02);
  wall.pose = s.base_from_optical * Eigen::Translation3d(0, 0, 1.51);
  wall.color_rgb = {40, 40, 44};
  primitives.push_back(wall);
  if (red_cell >= 0) {
    const double u = (red_cell % 4 + 0.5) * camera.width / 4.0;
    const double v = (red_cell / 4 + 0.5) * camera.height / 4.0;
    const double z = 0.8, depth_m = 0.1;
    const Eigen::Vector3d face((u - camera.cx) / camera.fx * z, (v - camera.cy) / camera.fy * z, z);
    RenderPrimitive red;
    red.shape = ShapeKind::kBox;
    red.size = Eigen::Vector3d(0.2, 0.15, depth_m);
    red.pose =
        s.base_from_optical * Eigen::Translation3d(face + Eigen::Vector3d(0, 0, depth_m / 2));
    red.color_rgb = {220, 30, 30};
    primitives.push_back(red);
    s.face_centre = s.base_from_optical * face;
  }
  Renderer renderer(camera);
  renderer.noise().enabled = false;
  renderer.render(primitives, s.base_from_optical, &s.frame);
  return s;
}

DepthView depth_view(const Frame& f) {
  DepthView d;
  d.width = f.width;
  d.height = f.height;
  d.row_stride = 2 * static_cast<size_t>(f.width);
  d.format = DepthView::Format::kU16Millimetres;
  d.data = reinterpret_cast<const uint8_t*>(f.depth_mm.data());
  return d;
}

cv::Mat rgb_of(Frame& f) {
  return cv::Mat(f.height, f.width, CV_8UC3, f.rgb.data());
}

TEST(LearnedDetector, TinyDarknetYoloFindsTheRedCellAndItIsLocalisedIn3D) {
  LearnedDetector detector(model_config(), temp_dir());
  EXPECT_EQ(detector.layout(), YoloLayout::kDarknet);
  ASSERT_EQ(detector.class_names().size(), 2u);
  const DetectionConfig config;
  const DepthNoiseConfig noise;
  const Intrinsics intrinsics = Intrinsics::from(robot().camera);
  for (int cell : {5, 10, 3}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Scene scene = render_scene(cell);
    const std::vector<ImageBox> boxes = detector.detect(rgb_of(scene.frame));
    ASSERT_EQ(boxes.size(), 1u);
    EXPECT_EQ(boxes[0].class_name, "yolo:red thing");
    EXPECT_EQ(boxes[0].class_id, 0);
    EXPECT_GT(boxes[0].confidence, 0.99f);
    // The box is the grid cell: 160 x 120 px of the 640 x 480 image.
    EXPECT_EQ(boxes[0].box, cv::Rect(cell % 4 * 160, cell / 4 * 120, 160, 120));

    size_t unlocalised = 99;
    const std::vector<Detection> found =
        localise_boxes(boxes, depth_view(scene.frame), intrinsics, scene.base_from_optical, config,
                       noise, &unlocalised);
    EXPECT_EQ(unlocalised, 0u);
    ASSERT_EQ(found.size(), 1u);
    EXPECT_EQ(found[0].class_name, "yolo:red thing");
    EXPECT_EQ(found[0].box, boxes[0].box);
    // The centroid of the face pixels in the box's central half: the face
    // centre, up to the 1 mm depth rounding.
    EXPECT_LT((found[0].position - scene.face_centre).norm(), 0.002)
        << found[0].position.transpose() << " vs " << scene.face_centre.transpose();
    // The covariance is the colour detectors' model: positive, small, symmetric.
    EXPECT_GT(found[0].covariance.trace(), 0.0);
    EXPECT_LT(found[0].covariance.trace(), 1e-5);
    EXPECT_LT((found[0].covariance - found[0].covariance.transpose()).norm(), 1e-15);
  }
}

TEST(LearnedDetector, NothingRedGivesNoBoxes) {
  LearnedDetector detector(model_config(), temp_dir());
  Scene scene = render_scene(-1);
  EXPECT_TRUE(detector.detect(rgb_of(scene.frame)).empty());
  EXPECT_TRUE(detector.detect(cv::Mat()).empty());
  EXPECT_TRUE(detector.detect(cv::Mat(480, 640, CV_8UC1, cv::Scalar(0))).empty());
}

TEST(LearnedDetector, BadModelFilesAreRefusedNamingTheFile) {
  YoloConfig c = model_config();
  c.model = "missing.weights";
  try {
    LearnedDetector d(c, temp_dir());
    FAIL() << "loaded a missing model";
  } catch (const VisionConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.weights"), std::string::npos) << e.what();
  }
  c = model_config();
  c.model_config = "";
  EXPECT_THROW(LearnedDetector(c, temp_dir()), VisionConfigError);
  c = model_config();
  c.model = "tiny.cfg";  // neither .weights nor .onnx
  EXPECT_THROW(LearnedDetector(c, temp_dir()), VisionConfigError);
  c = model_config();
  std::ofstream(temp_dir() + "/broken.cfg") << "[net]\nwidth=64\nheight=64\n\n[teleport]\nsize=1\n";
  c.model_config = "broken.cfg";
  try {
    LearnedDetector d(c, temp_dir());
    FAIL() << "loaded a broken cfg";
  } catch (const VisionConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("OpenCV cannot load it"), std::string::npos) << e.what();
  }
  c = model_config();
  c.classes = "no_such.names";
  EXPECT_THROW(LearnedDetector(c, temp_dir()), VisionConfigError);
  EXPECT_FALSE(learned_detector_configured(YoloConfig{}));
  EXPECT_TRUE(learned_detector_configured(model_config()));
}

// One output tensor of `rows` x (5 + classes) values.
cv::Mat tensor(const std::vector<std::vector<float>>& rows) {
  const int sizes[3] = {1, static_cast<int>(rows.size()), static_cast<int>(rows[0].size())};
  cv::Mat m(3, sizes, CV_32F);
  float* p = m.ptr<float>();
  for (const auto& r : rows)
    for (float v : r) *p++ = v;
  return m;
}

TEST(DecodeYolo, OnnxLayoutScalesFromInputPixelsAndMultipliesObjectness) {
  // 320 x 320 input, a 640 x 480 image: x scales by 2, y by 1.5.
  const cv::Mat out = tensor({
      {100, 100, 40, 20, 0.9f, 0.1f, 0.95f},  // class 1, score 0.855
      {102, 101, 40, 20, 0.8f, 0.1f, 0.90f},  // the same object, lower: suppressed
      {200, 50, 30, 30, 0.9f, 0.9f, 0.2f},    // class 0, score 0.81
      {250, 250, 30, 30, 0.5f, 0.9f, 0.1f},   // score 0.45 < 0.5: dropped
  });
  const std::vector<ImageBox> boxes = decode_yolo(
      {out}, YoloLayout::kOnnxYoloV5, cv::Size(640, 480), 320, 0.5, 0.4, {"cup", "ball"});
  ASSERT_EQ(boxes.size(), 2u);
  EXPECT_EQ(boxes[0].class_name, "yolo:ball");
  EXPECT_NEAR(boxes[0].confidence, 0.855f, 1e-5);
  EXPECT_EQ(boxes[0].box, cv::Rect(160, 135, 80, 30));
  EXPECT_EQ(boxes[1].class_name, "yolo:cup");
  EXPECT_NEAR(boxes[1].confidence, 0.81f, 1e-5);
  EXPECT_EQ(boxes[1].box, cv::Rect(370, 53, 60, 45));
}

TEST(DecodeYolo, DarknetLayoutIsNormalisedAndTakesTheClassScore) {
  const cv::Mat out = tensor({
      {0.5f, 0.5f, 0.25f, 0.5f, 0.99f, 0.0f, 0.0f, 0.7f},  // class 2 without a name
      {0.1f, 0.1f, 0.1f, 0.1f, 0.99f, 0.3f, 0.0f, 0.0f},   // below the threshold
  });
  const std::vector<ImageBox> boxes =
      decode_yolo({out}, YoloLayout::kDarknet, cv::Size(640, 480), 416, 0.5, 0.4, {"a", "b"});
  ASSERT_EQ(boxes.size(), 1u);
  EXPECT_EQ(boxes[0].class_name, "yolo:class2");
  EXPECT_EQ(boxes[0].box, cv::Rect(240, 120, 160, 240));
  EXPECT_FLOAT_EQ(boxes[0].confidence, 0.7f);
}

TEST(LocaliseBoxes, BoxesWithoutDepthAreCountedNotGuessed) {
  Scene scene = render_scene(5);
  std::vector<uint16_t> no_depth(scene.frame.depth_mm.size(), 0);
  DepthView empty = depth_view(scene.frame);
  empty.data = reinterpret_cast<const uint8_t*>(no_depth.data());
  std::vector<ImageBox> boxes(2);
  boxes[0].box = cv::Rect(160, 120, 160, 120);
  boxes[1].box = cv::Rect(700, 500, 50, 50);  // outside the image
  size_t unlocalised = 0;
  EXPECT_TRUE(localise_boxes(boxes, empty, Intrinsics::from(robot().camera),
                             scene.base_from_optical, DetectionConfig{}, DepthNoiseConfig{},
                             &unlocalised)
                  .empty());
  EXPECT_EQ(unlocalised, 2u);
}

}  // namespace
