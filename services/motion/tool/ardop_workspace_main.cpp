// ardop-workspace: draws where the arms can grasp over a horizontal plane, seen
// from above, with a scene's table, board and objects drawn in, as a PNG; and
// prints, for the scene's experiment, whether each arm reaches the points it
// serves (board cells, X-token supply, ball, handover, cup) and the largest
// square of reachable placements on the table. An offline tool (no LCM), like
// ardop-ik: the reachability maths is ardop_workspace (workspace.hpp).
//
//   ardop-workspace --scene config/scenes/tictactoe.yaml --out tictactoe.png
//   ardop-workspace --arm left --height -0.75 --max-tilt 45 --out left.png
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "ardop/description.hpp"
#include "ardop/motion/workspace.hpp"
#include "ardop/runtime/command_line.hpp"
#include "ardop/scene/scene.hpp"

namespace {

using ardop::ArmSide;
using ardop::motion::ReachMap;
using ardop::motion::ReachQuery;
namespace scene = ardop::scene;

// The drawn area, base frame (m), and the scale.
constexpr double kXMin = -0.15, kXMax = 0.85, kYMin = -0.85, kYMax = 0.85;
constexpr double kPixelsPerMetre = 400.0;
constexpr int kLegendRows = 96;  // px above the drawing for the legend

// Top view: x (forward) up the image, y (left) to the image's left.
cv::Point pixel(double x, double y) {
  return {static_cast<int>(std::lround((kYMax - y) * kPixelsPerMetre)),
          kLegendRows + static_cast<int>(std::lround((kXMax - x) * kPixelsPerMetre))};
}
cv::Point pixel3(const Eigen::Vector3d& p) {
  return pixel(p.x(), p.y());
}
cv::Point pixel(const Eigen::Vector2d& p) {
  return pixel(p.x(), p.y());
}
int pixels(double metres) {
  return std::max(1, static_cast<int>(std::lround(metres * kPixelsPerMetre)));
}
cv::Scalar bgr(const scene::Rgb& c) {
  return cv::Scalar(c[2], c[1], c[0]);
}

// An axis-aligned rectangle given by centre and size (base frame, m).
void rectangle(cv::Mat& image, const Eigen::Vector2d& centre, const Eigen::Vector2d& size,
               const cv::Scalar& colour, int thickness) {
  cv::rectangle(image, pixel(Eigen::Vector2d(centre + size / 2)),
                pixel(Eigen::Vector2d(centre - size / 2)), colour, thickness);
}

// A rectangle turned by yaw about its centre.
void turned_rectangle(cv::Mat& image, const Eigen::Vector2d& centre, double yaw,
                      const Eigen::Vector2d& size, const cv::Scalar& colour, int thickness) {
  std::vector<cv::Point> corners;
  const Eigen::Vector2d h = size / 2;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(-h.x(), -h.y()), Eigen::Vector2d(h.x(), -h.y()),
                                   Eigen::Vector2d(h.x(), h.y()), Eigen::Vector2d(-h.x(), h.y())}) {
    corners.push_back(pixel(Eigen::Vector2d(centre + Eigen::Rotation2Dd(yaw) * c)));
  }
  if (thickness < 0) {
    cv::fillConvexPoly(image, corners, colour);
  } else {
    cv::polylines(image, corners, true, colour, thickness);
  }
}

void draw_reach(cv::Mat& image, const ReachMap& map, const cv::Scalar& colour) {
  cv::Mat layer = image.clone();
  const int half = pixels(map.step_m / 2);
  for (int iy = 0; iy < map.ny; ++iy) {
    for (int ix = 0; ix < map.nx; ++ix) {
      if (!map.at(ix, iy)) continue;
      const cv::Point c = pixel(map.centre(ix, iy));
      cv::rectangle(layer, c - cv::Point(half, half), c + cv::Point(half, half), colour,
                    cv::FILLED);
    }
  }
  cv::addWeighted(layer, 0.45, image, 0.55, 0.0, image);
}

void draw_robot(cv::Mat& image, const ardop::RobotDescription& robot) {
  const cv::Scalar body(90, 90, 90);
  for (const ardop::BoxShape& box : robot.collision.body_boxes) {
    rectangle(image, box.center.head<2>(), box.size.head<2>(), body, 2);
  }
  for (int a = 0; a < ardop::kArmCount; ++a) {
    const Eigen::Vector3d shoulder = robot.arms[a].base_from_arm.translation();
    cv::circle(image, pixel3(shoulder), pixels(robot.collision.shoulder_radius), body, cv::FILLED);
    cv::putText(image, robot.arms[a].name + " shoulder", pixel3(shoulder) + cv::Point(-40, 28),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, body, 1, cv::LINE_AA);
  }
}

void draw_scene(cv::Mat& image, const scene::Scene& s) {
  if (s.table) {
    rectangle(image, s.table->center, s.table->size, bgr(s.table->colour), 2);
  }
  if (s.strip)
    turned_rectangle(image, s.strip->center, s.strip->yaw, s.strip->size, bgr(s.strip->colour), -1);
  if (s.board) {
    const scene::Board& b = *s.board;
    turned_rectangle(image, b.center, b.yaw, b.size, cv::Scalar(60, 60, 60), 1);
    const Eigen::Vector2d grid(b.cell_size.x() * scene::Board::kRows,
                               b.cell_size.y() * scene::Board::kCols);
    for (int row = 0; row < scene::Board::kRows; ++row) {
      for (int col = 0; col < scene::Board::kCols; ++col) {
        const Eigen::Vector3d c = b.cell_center(row, col);
        turned_rectangle(image, c.head<2>(), b.yaw, b.cell_size, bgr(b.line_colour), 1);
      }
    }
  }
  for (const scene::Box& box : s.boxes) {
    rectangle(image, box.center.head<2>(), box.size.head<2>(), bgr(box.colour), 2);
    cv::putText(image, box.name, pixel3(box.center) + cv::Point(-15, 4), cv::FONT_HERSHEY_SIMPLEX,
                0.4, bgr(box.colour), 1, cv::LINE_AA);
  }
  if (s.ball)
    cv::circle(image, pixel3(s.ball->center), pixels(s.ball->radius), bgr(s.ball->colour), 2);
  if (s.cup)
    cv::circle(image, pixel3(s.cup->base_center), pixels(s.cup->radius), bgr(s.cup->colour), 2);
  if (s.handover)
    rectangle(image, s.handover->center, s.handover->size, bgr(s.handover->colour), 2);
}

// The experiment's points: a ring where the serving arm reaches, a cross where not.
void draw_task_points(cv::Mat& image, const std::vector<ardop::motion::TaskPoint>& points) {
  for (const auto& p : points) {
    const cv::Point c = pixel3(p.position);
    if (p.reach.ok) {
      cv::circle(image, c, 5, cv::Scalar(0, 140, 0), 2, cv::LINE_AA);
    } else {
      cv::drawMarker(image, c, cv::Scalar(0, 0, 220), cv::MARKER_TILTED_CROSS, 12, 2);
    }
  }
}

void legend(cv::Mat& image, const std::vector<std::string>& lines) {
  int y = 18;
  for (const std::string& line : lines) {
    cv::putText(image, line, {8, y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    y += 18;
  }
}

}  // namespace

int main(int argc, char** argv) {
  ardop::runtime::CommandLine cli(
      "ardop-workspace",
      "Draws where the arms can grasp over a horizontal plane, with a scene, as a PNG (no LCM).");
  std::string scene_path = std::string(ARDOP_SOURCE_DIR) + "/config/scenes/pick_and_place.yaml";
  std::string arm = "both";
  std::string height = "auto";
  std::string out = "workspace.png";
  double max_tilt_deg = 30.0;
  double approach_distance_m = -1.0;
  double step_m = 0.01;
  bool check = false;
  cli.add_option("--scene", &scene_path, "scene file drawn in and checked");
  cli.add_option("--arm", &arm, "left, right or both");
  cli.add_option(
      "--height", &height,
      "m, height of the plane (auto: the ball's centre, else an X token's on the board)");
  cli.add_option("--max-tilt", &max_tilt_deg, "deg, approach at most this far from straight down",
                 ardop::runtime::NumberRange{0.0, 90.0, false});
  cli.add_option("--approach-distance", &approach_distance_m,
                 "m back along the approach that must be reachable too (-1: the scene's)",
                 ardop::runtime::NumberRange{-1.0, 0.5, false});
  cli.add_option("--step", &step_m, "m, grid step", ardop::runtime::NumberRange{0.002, 0.1, false});
  cli.add_option("--out", &out, "PNG file to write");
  cli.add_flag("--check", &check, "exit 1 if a point of the scene's experiment is not reached");
  if (const auto code = cli.parse(argc, argv)) return *code;
  if (arm != "left" && arm != "right" && arm != "both") {
    std::fprintf(stderr, "ardop-workspace: --arm must be left, right or both, not '%s'\n",
                 arm.c_str());
    return 2;
  }
  try {
    const ardop::RobotDescription robot = ardop::load_robot_description(cli.config_path());
    const scene::Scene s = scene::load_scene(scene_path);
    double z = ardop::motion::grasp_height_m(s);
    if (height != "auto") {
      char* end = nullptr;
      z = std::strtod(height.c_str(), &end);
      if (height.empty() || *end != '\0' || !std::isfinite(z)) {
        std::fprintf(stderr, "ardop-workspace: --height must be a number or auto\n");
        return 2;
      }
    }
    ReachQuery query;
    query.max_tilt_rad = max_tilt_deg * M_PI / 180.0;
    query.approach_distance_m = approach_distance_m < 0 ? s.approach_height_m : approach_distance_m;

    cv::Mat image(kLegendRows + pixels(kXMax - kXMin), pixels(kYMax - kYMin), CV_8UC3,
                  cv::Scalar(255, 255, 255));
    std::vector<std::string> lines = {
        "scene " + s.name + ", plane z = " + cv::format("%.3f", z) +
            " m, approach <= " + cv::format("%.0f", max_tilt_deg) + " deg from down, " +
            cv::format("%.0f", query.approach_distance_m * 100) + " cm approach",
        "green: left arm reaches, blue: right arm, teal: both; dark square: largest on the "
        "table; ring: task point reached, cross: not"};
    const Eigen::AlignedBox2d area(Eigen::Vector2d(kXMin, kYMin), Eigen::Vector2d(kXMax, kYMax));
    const std::optional<ardop::motion::Box> table = ardop::motion::table_box(s);
    const Eigen::AlignedBox2d on_table =
        s.table ? Eigen::AlignedBox2d(s.table->center - s.table->size / 2,
                                      s.table->center + s.table->size / 2)
                : area;
    for (ArmSide side : {ArmSide::kLeft, ArmSide::kRight}) {
      const std::string name = side == ArmSide::kLeft ? "left" : "right";
      if (arm != "both" && arm != name) continue;
      const ardop::motion::ReachChecker checker(robot, side, query, table);
      const ReachMap map = ardop::motion::reach_map(checker, area, z, step_m);
      const cv::Scalar colour =
          side == ArmSide::kLeft ? cv::Scalar(60, 200, 60) : cv::Scalar(230, 120, 40);
      draw_reach(image, map, colour);
      size_t count = 0;
      for (unsigned char r : map.reachable) count += r;
      Eigen::Vector2d centre;
      const double square = ardop::motion::largest_reachable_square_m(map, on_table, &centre);
      const std::string summary = cv::format(
          "%s arm: %.3f m2 reachable; largest square on the table %.0f cm at (%.2f, %.2f)",
          name.c_str(), count * step_m * step_m, square * 100, centre.x(), centre.y());
      lines.push_back(summary);
      std::printf("%s\n", summary.c_str());
      if (square > 0) {
        rectangle(image, centre, Eigen::Vector2d(square, square), colour * 0.5, 1);
      }
    }
    draw_robot(image, robot);
    draw_scene(image, s);
    const auto points = ardop::motion::task_points(robot, s, query);
    draw_task_points(image, points);
    int missed = 0;
    for (const auto& p : points) {
      std::printf("%-24s %-5s (%6.3f, %6.3f, %6.3f)  %s\n", p.what.c_str(),
                  p.arm == ArmSide::kLeft ? "left" : "right", p.position.x(), p.position.y(),
                  p.position.z(), p.reach.ok ? "reached" : "NOT REACHED");
      missed += p.reach.ok ? 0 : 1;
    }
    if (!points.empty()) {
      lines.push_back(cv::format("task points: %zu of %zu reached by their arm",
                                 points.size() - missed, points.size()));
    }
    legend(image, lines);
    if (!cv::imwrite(out, image, {cv::IMWRITE_PNG_COMPRESSION, 9})) {
      std::fprintf(stderr, "ardop-workspace: cannot write %s\n", out.c_str());
      return 1;
    }
    std::printf("wrote %s\n", out.c_str());
    return check && missed > 0 ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ardop-workspace: %s\n", e.what());
    return 1;
  }
}
