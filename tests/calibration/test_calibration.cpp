// Camera calibration on chessboard images rendered by the simulator's Kinect
// renderer (sim_ode/render, a box with a printed chessboard): the recovered
// intrinsics match the ones the images were rendered with (the description's
// and a different camera's), the camera: block goes into the description and
// loads, and the head extrinsic check finds the described pose exact and a
// mis-mounted camera's error; ardop-calibrate-camera does the same end to end.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "ardop/calibrate/calibration.hpp"
#include "ardop/calibrate/chessboard_views.hpp"

namespace {

using namespace ardop;
using namespace ardop::calibrate;

// Intrinsics tolerances, px: the renderer is an ideal pinhole, so what is left
// is corner localisation on 640 x 480 anti-aliased images (reprojection RMS
// ~0.07 px). With 12-16 views calibrateCamera's own standard deviation of fx,
// fy is ~0.6 px and of cx, cy ~0.8 px: the tolerance is about 3 of them
// (2 px of fx is 0.4 %).
constexpr double kFocalTolerance_px = 2.0;
constexpr double kCentreTolerance_px = 2.5;
constexpr double kDistortionTolerance = 0.02;  // |k1|, |k2|; |p1|, |p2| below 0.002
// Extrinsic check on the exact pose: the camera found within 2 mm and 0.1 degree.
constexpr double kPoseTolerance_m = 0.002;
constexpr double kPoseTolerance_deg = 0.1;

const RobotDescription& robot() {
  static const RobotDescription d = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return d;
}

const ChessboardSpec kSpec{9, 6, 0.025};

cv::Mat render_bgr(const CameraDescription& camera, const Eigen::Isometry3d& base_from_optical,
                   const Eigen::Isometry3d& base_from_board) {
  return render_chessboard(kSpec, camera, base_from_optical, base_from_board);
}

std::vector<Eigen::Isometry3d> views_of(const CameraDescription& camera, int count, uint32_t seed) {
  return calibration_views(kSpec, camera, count, seed);
}

IntrinsicsResult calibrate_rendered(const CameraDescription& camera, int count) {
  std::vector<std::vector<cv::Point2f>> corners;
  for (const Eigen::Isometry3d& view : views_of(camera, count, 5)) {
    std::vector<cv::Point2f> found;
    EXPECT_TRUE(
        find_corners(render_bgr(camera, Eigen::Isometry3d::Identity(), view), kSpec, &found));
    if (!found.empty()) corners.push_back(found);
  }
  return calibrate_intrinsics(corners, kSpec, cv::Size(camera.width, camera.height), {});
}

void expect_intrinsics(const IntrinsicsResult& r, const CameraDescription& c) {
  EXPECT_NEAR(r.fx, c.fx, kFocalTolerance_px);
  EXPECT_NEAR(r.fy, c.fy, kFocalTolerance_px);
  EXPECT_NEAR(r.cx, c.cx, kCentreTolerance_px);
  EXPECT_NEAR(r.cy, c.cy, kCentreTolerance_px);
  EXPECT_NEAR(r.distortion[0], 0.0, kDistortionTolerance);
  EXPECT_NEAR(r.distortion[1], 0.0, kDistortionTolerance);
  EXPECT_NEAR(r.distortion[2], 0.0, 0.002);
  EXPECT_NEAR(r.distortion[3], 0.0, 0.002);
  EXPECT_EQ(r.distortion[4], 0.0);  // k3 fixed
  EXPECT_LT(r.rms_px, 0.3);
}

TEST(ChessboardRender, SquaresLandWhereThePinholeProjectsThem) {
  const CameraDescription& c = robot().camera;
  Eigen::Isometry3d board = Eigen::Isometry3d::Identity();
  board.translation() = Eigen::Vector3d(0.01, -0.02, 0.7);
  const cv::Mat image = render_bgr(c, Eigen::Isometry3d::Identity(), board);
  const int cols = kSpec.inner_cols + 1, rows = kSpec.inner_rows + 1;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      const double x = 0.01 + (i + 0.5 - 0.5 * cols) * kSpec.square_m;
      const double y = -0.02 + (j + 0.5 - 0.5 * rows) * kSpec.square_m;
      const int u = static_cast<int>(std::lround(c.cx + c.fx * x / 0.7));
      const int v = static_cast<int>(std::lround(c.cy + c.fy * y / 0.7));
      const int grey = image.at<cv::Vec3b>(v, u)[1];
      if ((i + j) % 2 == 0) {
        EXPECT_LT(grey, 40) << "square " << i << "," << j << " should be dark";
      } else {
        EXPECT_GT(grey, 200) << "square " << i << "," << j << " should be light";
      }
    }
  }
  // Edges are anti-aliased: grey levels between the two exist.
  int between = 0;
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) {
      const int g = image.at<cv::Vec3b>(v, u)[1];
      between += g > 60 && g < 180;
    }
  }
  EXPECT_GT(between, 500);
}

TEST(Calibration, RecoversTheDescriptionIntrinsicsFromRenderedViews) {
  const IntrinsicsResult r = calibrate_rendered(robot().camera, 16);
  expect_intrinsics(r, robot().camera);
  EXPECT_EQ(r.width, 640);
  EXPECT_EQ(r.height, 480);
  EXPECT_EQ(r.view_rms_px.size(), 16u);
}

TEST(Calibration, RecoversADifferentCameraItWasRenderedWith) {
  CameraDescription other = robot().camera;
  other.fx = 562.0;
  other.fy = 555.0;
  other.cx = 331.0;
  other.cy = 228.5;
  const IntrinsicsResult r = calibrate_rendered(other, 16);
  expect_intrinsics(r, other);
  EXPECT_GT(std::fabs(r.fx - robot().camera.fx), 30.0);
}

TEST(Calibration, TooFewViewsIsAnError) {
  std::vector<std::vector<cv::Point2f>> views(3, std::vector<cv::Point2f>(54));
  EXPECT_THROW(calibrate_intrinsics(views, kSpec, cv::Size(640, 480), {}), CalibrationError);
  ChessboardSpec spec;
  EXPECT_TRUE(parse_pattern("7x5", &spec));
  EXPECT_EQ(spec.inner_cols, 7);
  EXPECT_FALSE(parse_pattern("7x", &spec));
  EXPECT_FALSE(parse_pattern("1x5", &spec));
  EXPECT_FALSE(parse_pattern("7x5x", &spec));
  // A view without the board finds nothing.
  cv::Mat blank(480, 640, CV_8UC3, cv::Scalar(48, 48, 56));
  std::vector<cv::Point2f> corners;
  EXPECT_FALSE(find_corners(blank, kSpec, &corners));
}

TEST(Calibration, CameraBlockReplacesTheDescriptionsAndLoads) {
  IntrinsicsResult r;
  r.width = 640;
  r.height = 480;
  r.fx = 521.25;
  r.fy = 523.5;
  r.cx = 317.75;
  r.cy = 242.125;
  r.distortion = {0.0123, -0.0456, 0.0007, -0.0008, 0.0};
  std::ifstream in(ARDOP_ROBOT_DESCRIPTION);
  std::stringstream text;
  text << in.rdbuf();
  const std::string block = camera_block_yaml(r, robot().camera, "test calibration");
  const std::string updated = replace_camera_block(text.str(), block);
  const RobotDescription d = parse_robot_description(updated, "updated");
  EXPECT_EQ(d.camera.fx, 521.25);
  EXPECT_EQ(d.camera.fy, 523.5);
  EXPECT_EQ(d.camera.cx, 317.75);
  EXPECT_EQ(d.camera.cy, 242.125);
  EXPECT_EQ(d.camera.distortion[0], 0.0123);
  EXPECT_EQ(d.camera.distortion[3], -0.0008);
  EXPECT_EQ(d.camera.depth_min, robot().camera.depth_min);
  EXPECT_EQ(d.camera.depth_max, robot().camera.depth_max);
  EXPECT_EQ(d.camera.rate, robot().camera.rate);
  // Everything else is unchanged, the comments included.
  EXPECT_EQ(d.serial.baud, robot().serial.baud);
  EXPECT_EQ(d.lengths.L1, robot().lengths.L1);
  EXPECT_NE(updated.find("# Serial link to the Arduino Mega."), std::string::npos);
  EXPECT_NE(updated.find("# Kinect v1 colour and depth"), std::string::npos);
  EXPECT_EQ(updated.find("fx: 525.0"), std::string::npos);
  // Applied twice, the block is replaced, not added.
  EXPECT_EQ(replace_camera_block(updated, block), updated);
  EXPECT_THROW(replace_camera_block("serial:\n  baud: 1\n", block), CalibrationError);
}

TEST(Calibration, ColourMessagesDecodeAndBadOnesAreRefused) {
  cv::Mat bgr_in(4, 6, CV_8UC3);
  for (int i = 0; i < 4 * 6 * 3; ++i) bgr_in.data[i] = static_cast<uint8_t>(i * 7);
  image_t msg;
  msg.width = 6;
  msg.height = 4;
  msg.row_stride = 18;
  msg.pixel_format = image_t::FORMAT_RGB8;
  msg.compression = image_t::COMPRESSION_NONE;
  cv::Mat rgb;
  cv::cvtColor(bgr_in, rgb, cv::COLOR_BGR2RGB);
  msg.data.assign(rgb.data, rgb.data + rgb.total() * 3);
  msg.size = static_cast<int32_t>(msg.data.size());
  cv::Mat out;
  std::string why;
  ASSERT_TRUE(decode_colour_image(msg, &out, &why)) << why;
  EXPECT_EQ(cv::norm(out, bgr_in, cv::NORM_INF), 0.0);
  // PNG-compressed, as a compressing publisher sends it.
  image_t png = msg;
  png.compression = image_t::COMPRESSION_PNG;
  ASSERT_TRUE(cv::imencode(".png", bgr_in, png.data));
  png.size = static_cast<int32_t>(png.data.size());
  ASSERT_TRUE(decode_colour_image(png, &out, &why)) << why;
  EXPECT_EQ(cv::norm(out, bgr_in, cv::NORM_INF), 0.0);
  image_t bad = msg;
  bad.data.resize(bad.data.size() - 1);
  bad.size = static_cast<int32_t>(bad.data.size());
  EXPECT_FALSE(decode_colour_image(bad, &out, &why));
  bad = msg;
  bad.size = 3;
  EXPECT_FALSE(decode_colour_image(bad, &out, &why));
  bad = msg;
  bad.pixel_format = image_t::FORMAT_DEPTH_U16_MM;
  EXPECT_FALSE(decode_colour_image(bad, &out, &why));
  EXPECT_NE(why.find("not a colour image"), std::string::npos);
  bad = png;
  bad.width = 7;
  EXPECT_FALSE(decode_colour_image(bad, &out, &why));
}

HeadView view_at(double pan, double tilt, const Eigen::Isometry3d& mounting) {
  return head_view(robot(), pan, tilt, mounting);
}

ExtrinsicCheck check_view(const HeadView& view) {
  const cv::Mat image = render_bgr(robot().camera, view.base_from_optical, view.base_from_board);
  std::vector<cv::Point2f> corners;
  EXPECT_TRUE(find_corners(image, kSpec, &corners));
  if (corners.empty()) return {};
  return check_extrinsic(corners, kSpec, robot().camera, view.base_from_board, view.base_from_h2);
}

TEST(ExtrinsicCheck, DescribedHeadPoseIsFoundExactly) {
  for (const auto& [pan, tilt] :
       {std::pair{0.0, -0.6}, std::pair{0.4, -0.9}, std::pair{-0.3, 0.2}}) {
    SCOPED_TRACE("pan " + std::to_string(pan) + " tilt " + std::to_string(tilt));
    const ExtrinsicCheck c = check_view(view_at(pan, tilt, Eigen::Isometry3d::Identity()));
    EXPECT_LT(c.translation_error_m, kPoseTolerance_m);
    EXPECT_LT(c.rotation_error_rad * 180 / M_PI, kPoseTolerance_deg);
    EXPECT_LT(c.reprojection_rms_px, 0.3);
    EXPECT_LT((c.optical_in_h2_rotation - robot().camera.optical_in_h2).norm(), 0.003);
    EXPECT_LT(c.optical_in_h2_translation_m.norm(), kPoseTolerance_m);
    EXPECT_EQ(optical_in_h2_yaml(c.optical_in_h2_rotation, 2),
              optical_in_h2_yaml(robot().camera.optical_in_h2, 2));
  }
}

TEST(ExtrinsicCheck, MisMountedCameraIsMeasured) {
  // The camera sits 12 mm off along H2's z and is turned 1.5 degrees about H2's y.
  Eigen::Isometry3d mounting = Eigen::Isometry3d::Identity();
  mounting.linear() =
      Eigen::AngleAxisd(1.5 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  mounting.translation() = Eigen::Vector3d(0, 0, 0.012);
  const ExtrinsicCheck c = check_view(view_at(0.1, -0.7, mounting));
  EXPECT_NEAR(c.translation_error_m, 0.012, kPoseTolerance_m);
  EXPECT_NEAR(c.rotation_error_rad * 180 / M_PI, 1.5, kPoseTolerance_deg);
  EXPECT_NEAR(c.optical_in_h2_translation_m.z(), 0.012, kPoseTolerance_m);
  const Eigen::Matrix3d expected = mounting.linear() * robot().camera.optical_in_h2;
  EXPECT_LT((c.optical_in_h2_rotation - expected).norm(), 0.003);
}

// --- ardop-calibrate-camera end to end -------------------------------------

int run(const std::string& command, std::string* output) {
  const std::string out_path = ::testing::TempDir() + "/calibrate_out_" + std::to_string(getpid());
  const int status = std::system((command + " >" + out_path + " 2>&1").c_str());
  std::ifstream in(out_path);
  std::stringstream text;
  text << in.rdbuf();
  *output = text.str();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string pose_text(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d t = T.translation();
  // R = Rz(yaw) Ry(pitch) Rx(roll).
  const Eigen::Matrix3d R = T.linear();
  const double pitch = std::asin(-R(2, 0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  char text[256];
  std::snprintf(text, sizeof(text), "%.9f,%.9f,%.9f,%.12f,%.12f,%.12f", t.x(), t.y(), t.z(), roll,
                pitch, yaw);
  return text;
}

TEST(CalibrateCameraTool, IntrinsicsUpdateTheDescriptionAndExtrinsicsPassOrFail) {
  const std::string dir = ::testing::TempDir() + "/calibrate_" + std::to_string(getpid());
  ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
  const CameraDescription& camera = robot().camera;
  std::string images;
  int k = 0;
  for (const Eigen::Isometry3d& view : views_of(camera, 12, 9)) {
    const std::string path = dir + "/view" + std::to_string(k++) + ".png";
    ASSERT_TRUE(cv::imwrite(path, render_bgr(camera, Eigen::Isometry3d::Identity(), view)));
    images += " " + path;
  }
  ASSERT_TRUE(cv::imwrite(dir + "/blank.png", cv::Mat(480, 640, CV_8UC3, cv::Scalar(50, 50, 50))));
  const std::string description = dir + "/ardop.yaml";
  ASSERT_EQ(std::system(("cp " ARDOP_ROBOT_DESCRIPTION " " + description).c_str()), 0);
  const std::string tool = std::string(ARDOP_BIN_DIR) + "/ardop-calibrate-camera";

  std::string out;
  ASSERT_EQ(run(tool + " intrinsics" + images + " " + dir + "/blank.png --update-description " +
                    description,
                &out),
            0)
      << out;
  EXPECT_NE(out.find("12 of 13 images used"), std::string::npos) << out;
  EXPECT_NE(out.find("blank.png: no 9 x 6 chessboard found, skipped"), std::string::npos) << out;
  EXPECT_NE(out.find("camera:\n"), std::string::npos) << out;
  const RobotDescription updated = load_robot_description(description);
  EXPECT_NEAR(updated.camera.fx, camera.fx, kFocalTolerance_px);
  EXPECT_NEAR(updated.camera.fy, camera.fy, kFocalTolerance_px);
  EXPECT_NEAR(updated.camera.cx, camera.cx, kCentreTolerance_px);
  EXPECT_NEAR(updated.camera.cy, camera.cy, kCentreTolerance_px);
  EXPECT_NE(updated.camera.fx, camera.fx);  // really rewritten from the measurement

  // Too few views, and an unreadable file: exit 1, the description untouched.
  const std::string before = updated.yaml_text;
  EXPECT_EQ(run(tool + " intrinsics " + dir + "/view0.png " + dir +
                    "/view1.png --update-description " + description,
                &out),
            1);
  EXPECT_NE(out.find("at least 6"), std::string::npos) << out;
  EXPECT_EQ(run(tool + " intrinsics " + dir + "/missing.png", &out), 1);
  EXPECT_NE(out.find("missing.png: cannot read"), std::string::npos) << out;
  EXPECT_EQ(load_robot_description(description).yaml_text, before);
  EXPECT_EQ(run(tool + " sideways " + dir + "/view0.png", &out), 2);

  // Extrinsic: the described head pose passes, a 15 mm offset fails (exit 3).
  const HeadView good = view_at(0.2, -0.6, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(cv::imwrite(dir + "/good.png",
                          render_bgr(camera, good.base_from_optical, good.base_from_board)));
  EXPECT_EQ(run(tool + " extrinsic " + dir + "/good.png --head 0.2,-0.6 --target " +
                    pose_text(good.base_from_board),
                &out),
            0)
      << out;
  EXPECT_NE(out.find("extrinsic OK"), std::string::npos) << out;
  Eigen::Isometry3d mounting = Eigen::Isometry3d::Identity();
  mounting.translation() = Eigen::Vector3d(0.015, 0, 0);
  const HeadView bad = view_at(0.2, -0.6, mounting);
  ASSERT_TRUE(cv::imwrite(dir + "/bad.png",
                          render_bgr(camera, bad.base_from_optical, bad.base_from_board)));
  EXPECT_EQ(run(tool + " extrinsic " + dir + "/bad.png --head 0.2,-0.6 --target " +
                    pose_text(bad.base_from_board),
                &out),
            3)
      << out;
  EXPECT_NE(out.find("OUTSIDE tolerance"), std::string::npos) << out;
  EXPECT_EQ(run(tool + " extrinsic " + dir + "/bad.png --head 0.2 --target 0,0,0,0,0,0", &out), 2);
  EXPECT_EQ(std::system(("rm -rf " + dir).c_str()), 0);
}

}  // namespace
