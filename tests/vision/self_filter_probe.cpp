// self_filter_probe: does ardop-vision's map keep voxels of the robot's own
// arm after the arm moved in front of the camera? With --sim --fast it starts
// the simulated stack in lock-step on an isolated bus (ardop-sim with the
// scene, ardop-controller on its pty, ardop-vision; all on simulated time, so
// the result does not depend on the machine's speed), arms, aims the head at
// the scene's Tic-Tac-Toe board (or the table's middle), swings the left arm
// out to --hand and back --moves times by joint targets at the
// joints' full speed (from and to the Tic-Tac-Toe rest pose), lets it rest,
// and then reads the map:
//  - remnants: occupied voxels higher than --clear-above over the table top
//    (nothing of the scene is that high: the X supply is held 8 cm up), and
//    voxels inside the resting arm's capsules;
//  - the lag behind which they were left: at every SIM_GROUND_TRUTH, the true
//    joint angles against the controller's ARDOP_JOINT_STATE interpolated at
//    that time (as vision interpolates it), per joint and as the largest
//    distance of an arm capsule's end (m).
// One line of figures; exit 0 if the remnants are at most --max-remnants.
//
//   self_filter_probe --sim --fast --scene config/scenes/tictactoe.yaml --moves 2
#include <octomap/OcTree.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/experiments/tictactoe_play.hpp"
#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/vision/joint_history.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::runtime;
using namespace ardop::experiments;

namespace {
// The head and arm angles of a joint list, by the description's names.
bool robot_joints(const RobotDescription& robot, const std::vector<std::string>& names,
                  const std::vector<double>& positions, vision::RobotJoints* out) {
  auto find = [&](int id, double* value) {
    for (size_t i = 0; i < names.size() && i < positions.size(); ++i) {
      if (names[i] == robot.joints[id].name) {
        *value = positions[i];
        return true;
      }
    }
    return false;
  };
  bool ok = find(robot.head_joint_ids[0], &out->head_pan_rad) &&
            find(robot.head_joint_ids[1], &out->head_tilt_rad);
  for (int i = 0; i < kArmJointCount && ok; ++i) {
    ok = find(robot.arm(ArmSide::kLeft).joint_ids[i], &out->left[i]) &&
         find(robot.arm(ArmSide::kRight).joint_ids[i], &out->right[i]);
  }
  return ok;
}

std::vector<double> parse_list(const std::string& text) {
  std::vector<double> values;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) values.push_back(std::stod(item));
  return values;
}
}  // namespace

int main(int argc, char** argv) {
  ExperimentArgs args = prepare_experiment(argc, argv);
  CommandLine cli("self_filter_probe",
                  "Moves the left arm in front of the camera and counts the arm's voxels left in "
                  "ardop-vision's map, with the joint-state lag behind them.");
  bool sim = false, fast = false;
  std::string scene_path, hand_text = "0.24,0.42,-0.62";
  int moves = 2, max_remnants = 0;
  double camera_rate_hz = 10, clear_above_m = 0.12, rest_s = 2.0;
  cli.add_flag("--sim", &sim, "start the simulated stack on an isolated bus (use with --fast)");
  cli.add_flag("--fast", &fast, "lock-step (simulated time)");
  cli.add_option("--scene", &scene_path, "FILE: the scene (its board is where the head looks)");
  cli.add_option("--hand", &hand_text,
                 "m, x,y,z of the left hand (DH frame 6, pointing down) at each swing's far end");
  cli.add_option("--moves", &moves, "out-and-back swings");
  cli.add_option("--camera-rate", &camera_rate_hz, "Hz of the simulated Kinect",
                 NumberRange::positive());
  cli.add_option("--clear-above", &clear_above_m,
                 "m over the table top above which no voxel belongs to the scene",
                 NumberRange::positive());
  cli.add_option("--rest", &rest_s, "s the arm rests before the map is read",
                 NumberRange::positive());
  cli.add_option("--max-remnants", &max_remnants, "largest number of arm voxels accepted");
  return run_process(cli, args.argc(), args.argv(), [&](Node& node) {
    if (!sim) throw StartupError("--sim is required (the probe moves the simulated arm)");
    if (scene_path.empty()) throw StartupError("--scene FILE is required");
    const std::vector<double> hand_xyz = parse_list(hand_text);
    if (hand_xyz.size() != 3) throw StartupError("--hand needs x,y,z");
    const RobotDescription& robot = node.robot();
    const scene::Scene scene = scene::load_scene(scene_path);
    if (!scene.table) throw StartupError("the scene has no table (the remnant test's height)");
    const scene::Table& table = *scene.table;
    SimStackOptions options;
    options.bin_dir = own_bin_dir() + "/../bin";
    options.config_path = cli.config_path();
    options.run_dir = "/tmp/ardop-self-filter-probe-" + std::to_string(getpid());
    options.fast = fast;
    options.scene = scene_path;
    options.camera_rate_hz = camera_rate_hz;
    options.motion = false;
    SimStack stack(options);
    Session session(node, &stack);

    // Truth and estimate, kept whole (a few thousand samples).
    vision::JointHistory estimates(static_cast<int64_t>(0.1e6), 1u << 20);
    std::vector<std::pair<int64_t, vision::RobotJoints>> truths;
    bool recording = false, started = false;
    std::vector<std::pair<int64_t, vision::RobotJoints>> early_truths;  // before the arm holds
    node.subscribe<joint_state_t>(channels::kJointState, [&](const joint_state_t& m) {
      vision::RobotJoints j;
      if (robot_joints(robot, m.name, m.position, &j)) estimates.add(m.utime, j);
    });
    session.on_ground_truth([&](const sim_ground_truth_t& m) {
      vision::RobotJoints j;
      if (!robot_joints(robot, m.joint_name, m.joint_position, &j)) return;
      if (recording) {
        truths.emplace_back(m.utime, j);
      } else if (!started) {
        early_truths.emplace_back(m.utime, j);
      }
    });
    std::optional<octomap_t> map;
    node.subscribe<octomap_t>(channels::kOctomap, [&](const octomap_t& m) { map = m; });

    std::string why;
    const Eigen::Vector3d look_at =
        scene.board ? Eigen::Vector3d(scene.board->center.x(), scene.board->center.y(), table.top_z)
                    : Eigen::Vector3d(table.center.x(), 0.2, table.top_z);
    const tictactoe::HeadAim aim = tictactoe::aim_head_at(motion::HeadKinematics(robot), look_at);
    // The swing's far end: the hand over the board pointing down, the IK
    // branch nearest the rest pose.
    const motion::ArmKinematics left(robot, ArmSide::kLeft);
    const motion::JointVector rest_q = tictactoe::rest_pose(ArmSide::kLeft);
    const Eigen::Vector3d hand(hand_xyz[0], hand_xyz[1], hand_xyz[2]);
    motion::IkSolutions solutions;
    motion::AnalyticIk(left).solve_approach_all(hand, -Eigen::Vector3d::UnitZ(), rest_q, solutions);
    if (solutions.count == 0) throw StartupError("--hand: out of the left arm's reach");
    const std::vector<double> pose(solutions.q[0].data(), solutions.q[0].data() + kArmJointCount);
    std::vector<std::string> names;
    for (int id : robot.arm(ArmSide::kLeft).joint_ids) names.push_back(robot.joints[id].name);
    // The Tic-Tac-Toe rest (upper arm forward and up, forearm folded down, the
    // hand beside the body above the table), where the remnants were seen.
    const std::vector<double> rest(rest_q.data(), rest_q.data() + kArmJointCount);
    if (!session.wait_for_processes(stack.process_names(), 60, &why) || !session.arm(20, &why) ||
        !(started = true) || !session.point_head(aim.pan_rad, aim.tilt_rad, 20, &why) ||
        !session.pause(1.0, &why)) {
      ARDOP_LOG_ERROR("%s (logs in %s)", why.c_str(), options.run_dir.c_str());
      return 1;
    }
    // Occupied voxels of the latest map higher than clear_above over the table
    // and inside the arm's capsules at `joints` (true angles).
    struct Remnants {
      int high = 0, in_arm = 0;
      std::string examples;
    };
    const motion::RobotBody body = motion::robot_body(robot);
    auto remnants_in_map = [&](const motion::JointVector& joints, Remnants* out) {
      octomap::OcTree tree(map->resolution);
      std::stringstream stream(std::string(map->data.begin(), map->data.end()));
      if (!tree.readBinary(stream)) return false;
      const auto capsules = motion::arm_capsules(left, body, joints);
      const double clear_z = table.top_z + clear_above_m;
      for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
        if (!tree.isNodeOccupied(*it)) continue;
        const Eigen::Vector3d p(it.getX(), it.getY(), it.getZ());
        bool inside = false;
        for (const motion::Capsule& c : capsules) {
          const Eigen::Vector3d ab = c.b - c.a;
          const double t =
              std::clamp((p - c.a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
          inside = inside || (p - c.a - t * ab).norm() <= c.radius;
        }
        const bool is_high = p.z() > clear_z;
        out->high += is_high;
        out->in_arm += inside;
        if ((is_high || inside) && out->examples.size() < 200) {
          char text[64];
          std::snprintf(text, sizeof text, " (%.3f, %.3f, %.3f)", p.x(), p.y(), p.z());
          out->examples += text;
        }
      }
      return true;
    };
    Remnants before;
    {
      const int64_t settled_utime = session.now_utime();
      if (!session.wait_until([&] { return map && map->utime > settled_utime; }, 10, &why) ||
          !remnants_in_map(motion::JointVector::Zero(), &before)) {
        ARDOP_LOG_ERROR("no map before the swings: %s", why.c_str());
        return 1;
      }
      std::printf("self_filter_probe: before the swings %d voxels high:%s\n", before.high,
                  before.examples.c_str());
    }
    recording = true;
    if (!session.move_joints(names, rest, 0.02, 20, &why)) {
      ARDOP_LOG_ERROR("to the rest pose: %s (logs in %s)", why.c_str(), options.run_dir.c_str());
      return 1;
    }
    for (int k = 0; k < moves; ++k) {
      if (!session.move_joints(names, pose, 0.02, 20, &why) || !session.pause(0.3, &why) ||
          !session.move_joints(names, rest, 0.02, 20, &why)) {
        ARDOP_LOG_ERROR("swing %d: %s (logs in %s)", k + 1, why.c_str(), options.run_dir.c_str());
        return 1;
      }
    }
    if (!session.pause(rest_s, &why)) {
      ARDOP_LOG_ERROR("%s (logs in %s)", why.c_str(), options.run_dir.c_str());
      return 1;
    }
    recording = false;
    const int64_t rested_utime = session.now_utime();
    if (!session.wait_until([&] { return map && map->utime > rested_utime; }, 10, &why) ||
        !session.fresh_ground_truth(5, &why)) {
      ARDOP_LOG_ERROR("no map after the rest: %s (logs in %s)", why.c_str(),
                      options.run_dir.c_str());
      return 1;
    }

    // The lag: truth against the interpolated estimate.
    double worst_head_before_arm_rad = 0;
    for (const auto& [utime, truth] : early_truths) {
      vision::RobotJoints estimate;
      if (estimates.at(utime, &estimate) != vision::JointLookup::kOk) continue;
      worst_head_before_arm_rad = std::max({worst_head_before_arm_rad,
                                            std::fabs(truth.head_tilt_rad - estimate.head_tilt_rad),
                                            std::fabs(truth.head_pan_rad - estimate.head_pan_rad)});
    }
    std::printf(
        "self_filter_probe: before the arm held, the head's estimate was off by up to %.3f rad\n",
        worst_head_before_arm_rad);
    // As vision takes it: the estimate at the same time; for comparison, one
    // servo time constant (1 / servo_position_gain) earlier.
    const int64_t lag_us = std::llround(1e6 / robot.dynamics.servo_position_gain);
    struct Lag {
      std::array<double, kArmJointCount> joint_rad{};
      double capsule_m = 0;
      size_t compared = 0;
    };
    auto lag_of = [&](int64_t delay_us) {
      Lag lag;
      for (const auto& [utime, truth] : truths) {
        vision::RobotJoints estimate;
        if (estimates.at(utime - delay_us, &estimate) != vision::JointLookup::kOk) continue;
        ++lag.compared;
        for (int i = 0; i < kArmJointCount; ++i)
          lag.joint_rad[i] =
              std::max(lag.joint_rad[i], std::fabs(truth.left[i] - estimate.left[i]));
        const auto a = motion::arm_capsules(left, body, truth.left);
        const auto b = motion::arm_capsules(left, body, estimate.left);
        for (size_t c = 0; c < a.size(); ++c)
          lag.capsule_m =
              std::max({lag.capsule_m, (a[c].a - b[c].a).norm(), (a[c].b - b[c].b).norm()});
      }
      return lag;
    };
    const Lag same_time = lag_of(0), delayed = lag_of(lag_us);
    const size_t compared = same_time.compared;
    const auto& worst_joint_rad = same_time.joint_rad;
    std::printf(
        "self_filter_probe: truth vs the estimate %.0f ms earlier: capsule ends up to %.1f mm, "
        "joints s0..s2 up to %.3f %.3f %.3f rad\n",
        1e-3 * lag_us, 1e3 * delayed.capsule_m, delayed.joint_rad[0], delayed.joint_rad[1],
        delayed.joint_rad[2]);
    vision::RobotJoints true_rest;
    const sim_ground_truth_t& gt = *session.ground_truth();
    robot_joints(robot, gt.joint_name, gt.joint_position, &true_rest);
    Remnants after;
    if (!remnants_in_map(true_rest.left, &after)) {
      ARDOP_LOG_ERROR("the map does not parse");
      return 1;
    }
    const int high = after.high, in_arm = after.in_arm;
    const std::string& examples = after.examples;
    const int remnants = std::max(high, in_arm);

    std::printf(
        "self_filter_probe: %d swings, %zu truth samples compared; vs the estimate at the same "
        "time (vision's): capsule ends up to %.1f mm, joints s0..s5 up to %.3f %.3f %.3f "
        "%.3f %.3f %.3f rad; map: %d "
        "occupied voxels higher than %.2f m over the table, %d inside the resting arm%s%s\n",
        moves, compared, 1e3 * same_time.capsule_m, worst_joint_rad[0], worst_joint_rad[1],
        worst_joint_rad[2], worst_joint_rad[3], worst_joint_rad[4], worst_joint_rad[5], high,
        clear_above_m, in_arm, examples.empty() ? "" : ":", examples.c_str());
    const bool ok = remnants <= max_remnants && compared > 0;
    std::printf("self_filter_probe: %s (logs in %s)\n", ok ? "ok" : "FAILED",
                options.run_dir.c_str());
    return ok ? 0 : 1;
  });
}
