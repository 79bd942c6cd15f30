// ardop-vision's ball and cup wherever the pick-and-place experiment puts
// them: the scene of config/scenes/pick_and_place.yaml built by ardop-sim's
// own world and Kinect renderer (ardop_sim_physics, ardop_sim_render, the
// Kinect noise model on), both arms at the experiment's ready pose, the ball
// and the cup moved to a grid of placements on their arms' halves of the
// table that the experiment's planner reaches (the placements
// RandomPlacements accepts), the head aimed at each object as
// ardop-pick-place aims it (aim_head), and ardop-vision's detector locating
// it; compared with the world's truth (x y: where ardop-pick-place acts;
// the cup's rim height it takes from the table). Lock-step and seeded: the
// test steps the world and renders when it chooses, the same every run.
//
// ARDOP_VISION_MAP_STEP_M=0.02 (environment) sweeps a finer grid and prints
// every placement's error (the error map of docs/performance.md, vision).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "ardop/experiments/pick_place_trial.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/sim/renderer.hpp"
#include "ardop/sim/scene_objects.hpp"
#include "ardop/sim/world.hpp"
#include "ardop/vision/detectors.hpp"
#include "ardop/vision/vision_config.hpp"

namespace {

using namespace ardop;
namespace pp = ardop::experiments::pick_place;

const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}
const scene::Scene& pick_place_scene() {
  static const scene::Scene s =
      scene::load_scene(ARDOP_SOURCE_DIR "/config/scenes/pick_and_place.yaml");
  return s;
}
const vision::VisionConfig& vision_config() {
  static const vision::VisionConfig c =
      vision::load_vision_config(ARDOP_SOURCE_DIR "/config/vision.yaml");
  return c;
}

// The planner as ardop-pick-place builds it: the same reach and the same ready poses.
pp::PlanParams experiment_params(const pp::TrialGeometry& g) {
  return pp::experiment_plan_params(g, robot().collision);
}

void run(sim::World& world, double seconds) {
  const int64_t n = std::llround(seconds / world.step_s());
  for (int64_t i = 0; i < n; ++i) world.step();
}

struct Sighting {
  bool seen = false;                                // exactly one detection of the class
  int count = 0;                                    // detections of the class
  Eigen::Vector3d found = Eigen::Vector3d::Zero();  // m, vision's (ball centre, cup rim centre)
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();  // m, the world's
  double error_xy_m = 0;                            // m, horizontal distance
  int pixels = 0;                                   // object pixels with the robot in the view
  int pixels_unoccluded = 0;                        // the same without the robot drawn
  std::vector<Eigen::Vector3d> all;                 // m, every detection of the class
  double visible() const {
    return pixels_unoccluded > 0 ? static_cast<double>(pixels) / pixels_unoccluded : 0.0;
  }
};

// The experiment's world: the scene, both arms at their ready pose with the
// grippers open, the head aimed as ardop-pick-place aims it.
class PickPlaceView {
 public:
  explicit PickPlaceView(uint64_t seed)
      : geometry_(pp::geometry_of(pick_place_scene())),
        planner_(robot(), experiment_params(geometry_)),
        renderer_(robot().camera, seed) {
    exact_.noise().enabled = false;
    std::vector<sim::RenderPrimitive> robot_only;
    world_.render_primitives(&robot_only);
    robot_primitives_ = robot_only.size();
    for (const sim::ObjectSpec& spec : sim::scene_objects(pick_place_scene()))
      EXPECT_EQ(world_.add_object(spec), sim::ObjectResult::kOk) << spec.name;
    for (size_t id = 0; id < robot().joints.size(); ++id) world_.set_target_rad(int(id), 0.0);
    // The ready poses as ardop-pick-place chooses them (its main: the stand's
    // planner, hiding none of the places an object may stand, 4 cm apart).
    pp::PlanParams stand_params;
    stand_params.way_extra_margin_m = 0.0;
    const pp::PickPlacePlanner stand_planner(robot(), stand_params);
    const std::vector<pp::SightLine> object_tops = pp::table_sight_lines(
        robot(), planner_, geometry_, 2 * geometry_.ball_radius_m, pp::kSightGridStep_m);
    const scene::Table& table = *pick_place_scene().table;
    for (ArmSide arm : {ArmSide::kLeft, ArmSide::kRight}) {
      std::string why;
      int hidden = 0;
      const auto ready = pp::ready_pose(stand_planner, arm, table.center.x() - 0.5 * table.size.x(),
                                        geometry_.table_top_z_m, pp::kReadyHeight_m, object_tops,
                                        geometry_.ball_radius_m, &hidden, &why);
      EXPECT_TRUE(ready) << why;
      if (!ready) continue;
      const ArmDescription& a = robot().arm(arm);
      for (int k = 0; k < kArmJointCount; ++k) world_.set_target_rad(a.joint_ids[k], ready->q[k]);
      world_.set_target_rad(a.gripper_id, robot().joints[a.gripper_id].limits.max_position);
    }
    run(world_, 3.0);
  }

  const pp::TrialGeometry& geometry() const { return geometry_; }
  const pp::PickPlacePlanner& planner() const { return planner_; }
  sim::Renderer& renderer() { return renderer_; }

  // The ball at `ball` (its centre) and the cup standing at `cup_base`.
  void place(const Eigen::Vector3d& ball, const Eigen::Vector3d& cup_base) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = cup_base + Eigen::Vector3d(0, 0, 0.5 * geometry_.cup_height_m);
    world_.move_object(pick_place_scene().cup->name, pose);
    pose.translation() = ball;
    world_.move_object(pick_place_scene().ball->name, pose);
    run(world_, 0.3);
  }

  // The head aimed at `target` (as ardop-pick-place's look_at), one frame, the
  // detection of `cls` ("ball" or "cup") against the truth.
  Sighting look(const Eigen::Vector3d& target, const std::string& cls) {
    const pp::HeadAim aim = pp::aim_head(robot(), target);
    const int pan = robot().head_joint_ids[0], tilt = robot().head_joint_ids[1];
    world_.set_target_rad(pan, aim.pan_rad);
    world_.set_target_rad(tilt, aim.tilt_rad);
    for (int i = 0; i < 300; ++i) {  // until the servos got there (3 s at most)
      run(world_, 0.01);
      if (std::fabs(world_.joint_position(pan) - aim.pan_rad) < 0.003 &&
          std::fabs(world_.joint_position(tilt) - aim.tilt_rad) < 0.003 &&
          std::fabs(world_.joint_velocity(pan)) < 0.01 &&
          std::fabs(world_.joint_velocity(tilt)) < 0.01)
        break;
    }
    std::vector<sim::RenderPrimitive> primitives;
    world_.render_primitives(&primitives);
    sim::Frame frame;
    renderer_.render(primitives, world_.base_from_camera_optical(), &frame);
    // Vision locates with the head angles it is told (the joint states), not the truth.
    const motion::HeadKinematics head(robot());
    const Eigen::Isometry3d cam =
        head.base_from_camera_optical(world_.joint_position(pan), world_.joint_position(tilt));
    const cv::Mat rgb(frame.height, frame.width, CV_8UC3, frame.rgb.data());
    const vision::DepthView depth{frame.width, frame.height, 2 * static_cast<size_t>(frame.width),
                                  vision::DepthView::Format::kU16Millimetres,
                                  reinterpret_cast<const uint8_t*>(frame.depth_mm.data())};
    vision::DetectionResult result;
    detector_.detect(rgb, depth, cam, &result);

    Sighting s;
    const scene::Scene& sc = pick_place_scene();
    const std::string& name = cls == "ball" ? sc.ball->name : sc.cup->name;
    s.truth = world_.object_pose(name) *
              Eigen::Vector3d(0, 0, cls == "ball" ? 0.0 : 0.5 * geometry_.cup_height_m);
    for (const vision::Detection& d : result.detections) {
      if (d.class_name != cls) continue;
      ++s.count;
      s.found = d.position;
      s.all.push_back(d.position);
    }
    s.seen = s.count == 1;
    s.error_xy_m = (s.found - s.truth).head<2>().norm();
    // Occlusion: the object's pixels drawn alone, and those of them still its
    // own (the same depth) with the robot drawn too (no noise in either).
    const std::array<uint8_t, 3> colour = world_.object_spec(name)->color_rgb;
    std::vector<sim::RenderPrimitive> alone,
        with_robot(primitives.begin(), primitives.begin() + robot_primitives_);
    for (size_t i = robot_primitives_; i < primitives.size(); ++i) {
      if (primitives[i].color_rgb != colour) continue;
      alone.push_back(primitives[i]);
      with_robot.push_back(primitives[i]);
    }
    sim::Frame a, b;
    exact_.render(alone, world_.base_from_camera_optical(), &a);
    exact_.render(with_robot, world_.base_from_camera_optical(), &b);
    for (size_t i = 0; i < a.depth_mm.size(); ++i) {
      if (a.depth_mm[i] == 0) continue;
      ++s.pixels_unoccluded;
      s.pixels += b.depth_mm[i] == a.depth_mm[i];
    }
    return s;
  }

 private:
  sim::World world_{robot()};
  pp::TrialGeometry geometry_;
  pp::PickPlacePlanner planner_;
  sim::Renderer renderer_;
  sim::Renderer exact_{robot().camera};
  vision::Intrinsics intrinsics_ = vision::Intrinsics::from(robot().camera);
  vision::Detector detector_{vision_config().detection, vision_config().depth_noise, intrinsics_};
  size_t robot_primitives_ = 0;
};

// Grid points (step m) of an object of `radius` on its arm's half of the
// table, clear of the stand, that the experiment's planner reaches with the
// other object at its scene placement (the placements RandomPlacements
// accepts: its reach test is per object, the two only keep apart).
std::vector<Eigen::Vector2d> reachable_grid(const PickPlaceView& view, bool ball, double step) {
  const pp::TrialGeometry& g = view.geometry();
  const double r = ball ? g.ball_radius_m : g.cup_radius_m;
  std::vector<Eigen::Vector2d> out;
  const Eigen::AlignedBox2d& top = g.table_top;
  for (double x = top.min().x() + r; x <= top.max().x() - r + 1e-9; x += step) {
    for (double y = ball ? r : top.min().y() + r; y <= (ball ? top.max().y() - r : -r) + 1e-9;
         y += step) {
      const Eigen::Vector2d p(x, y);
      const Eigen::Vector2d q =
          p.cwiseMax(g.stand_footprint.min()).cwiseMin(g.stand_footprint.max());
      if ((p - q).norm() < r + pp::RandomPlacements::kFootprintGap_m) continue;
      const Eigen::Vector2d other = ball ? g.cup_home : g.ball_home;
      if ((p - other).norm() <
          g.ball_radius_m + g.cup_radius_m + pp::RandomPlacements::kFootprintGap_m)
        continue;
      const pp::Placement placement =
          ball ? pp::placement_from(g, {x, y, 0}, false, {other.x(), other.y(), 0}, false)
               : pp::placement_from(g, {other.x(), other.y(), 0}, false, {x, y, 0}, false);
      if (view.planner().plan(pp::planner_scene(g, placement.ball_m, placement.cup_base_m)).plan)
        out.push_back(p);
    }
  }
  return out;
}

// The bound and when it applies. 2 mm: issue 11's median localisation goal,
// here required of every placement, because ardop-pick-place acts on these
// positions directly (the ball it grasps, the cup it drops into) and the whole
// chain must stay within 5 mm (docs/experiments.md), with the grasp and the
// servos taking the rest. It applies where at least half of the object is in
// view: where the arm at its ready pose hides more, that is the ready pose's
// matter (such placements are counted and printed, not scored).
constexpr double kBound_m = 0.002;
constexpr double kMinVisible = 0.5;

struct Sweep {
  std::vector<double> errors_mm;  // per placement scored
  std::vector<std::string> hidden, failures;
};

// Looks at `cls` at each placement (the other object at its scene placement).
Sweep sweep(PickPlaceView& view, bool ball, const std::vector<Eigen::Vector2d>& at, bool print) {
  const pp::TrialGeometry& g = view.geometry();
  Sweep out;
  for (const Eigen::Vector2d& p : at) {
    const Eigen::Vector2d other = ball ? g.cup_home : g.ball_home;
    const pp::Placement placement =
        ball ? pp::placement_from(g, {p.x(), p.y(), 0}, false, {other.x(), other.y(), 0}, false)
             : pp::placement_from(g, {other.x(), other.y(), 0}, false, {p.x(), p.y(), 0}, false);
    view.place(placement.ball_m, placement.cup_base_m);
    const Sighting s =
        view.look(ball ? placement.ball_m : placement.cup_base_m, ball ? "ball" : "cup");
    char line[256];
    std::snprintf(line, sizeof line,
                  "%s at (%.3f, %.3f): %d detections, error %.2f mm (dx %+.2f dy %+.2f), %.0f %% "
                  "in view",
                  ball ? "ball" : "cup", s.truth.x(), s.truth.y(), s.count, 1e3 * s.error_xy_m,
                  1e3 * (s.found.x() - s.truth.x()), 1e3 * (s.found.y() - s.truth.y()),
                  100 * s.visible());
    std::string text = line;
    for (const Eigen::Vector3d& d : s.all) {
      std::snprintf(line, sizeof line, " [%.4f %.4f %.4f]", d.x(), d.y(), d.z());
      text += line;
    }
    if (print) std::printf("%s\n", text.c_str());
    if (s.visible() < kMinVisible) {
      out.hidden.push_back(text);
      continue;
    }
    if (!s.seen || s.error_xy_m > kBound_m) out.failures.push_back(text);
    if (s.seen) out.errors_mm.push_back(1e3 * s.error_xy_m);
  }
  return out;
}

void summarise(const char* what, Sweep s) {
  std::sort(s.errors_mm.begin(), s.errors_mm.end());
  auto quantile = [&](double q) {
    return s.errors_mm.empty() ? NAN
                               : s.errors_mm[std::min(s.errors_mm.size() - 1,
                                                      static_cast<size_t>(q * s.errors_mm.size()))];
  };
  std::printf(
      "%s: %zu placements scored, error median %.2f p90 %.2f max %.2f mm; %zu failed; %zu hidden "
      "(less than %.0f %% in view)\n",
      what, s.errors_mm.size(), quantile(0.5), quantile(0.9),
      s.errors_mm.empty() ? NAN : s.errors_mm.back(), s.failures.size(), s.hidden.size(),
      100 * kMinVisible);
  for (const std::string& h : s.hidden) std::printf("  hidden: %s\n", h.c_str());
}

// The grid (4 cm; ARDOP_VISION_MAP_STEP_M sets another and prints every
// placement) and the placements of the coordinator's 100-trial batch (seed
// 1000) where main's cup fit was 0.5-3.3 cm off and the balls it did not see.
TEST(PickPlaceVision, BallAndCupWithin2mmAtEveryReachablePlacement) {
  PickPlaceView view(7);
  const char* step_text = std::getenv("ARDOP_VISION_MAP_STEP_M");
  const double step = step_text ? std::atof(step_text) : 0.04;
  ASSERT_GT(step, 0.005);
  std::vector<Eigen::Vector2d> cups = reachable_grid(view, false, step);
  std::vector<Eigen::Vector2d> balls = reachable_grid(view, true, step);
  ASSERT_GT(cups.size(), 50u);  // the grid covers the reach, not a corner of it
  ASSERT_GT(balls.size(), 50u);
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0.213, -0.163), Eigen::Vector2d(0.228, -0.127),
                                   Eigen::Vector2d(0.249, -0.393), Eigen::Vector2d(0.180, -0.406)})
    cups.push_back(c);
  for (const Eigen::Vector2d& b : {Eigen::Vector2d(0.213, 0.535), Eigen::Vector2d(0.191, 0.451)})
    balls.push_back(b);
  const Sweep cup = sweep(view, false, cups, step_text != nullptr);
  const Sweep ball = sweep(view, true, balls, step_text != nullptr);
  summarise("cup rim centre", cup);
  summarise("ball centre", ball);
  for (const std::string& f : cup.failures) ADD_FAILURE() << f;
  for (const std::string& f : ball.failures) ADD_FAILURE() << f;
}

}  // namespace
