// The closed loop, end to end: ardop-sim (lock-step, --fast), ardop-controller
// on the simulator's pty and ardop-motion, all --sim-time, on an isolated bus
// (SimStack). The robot must MOVE: ardop-motion plans a joint goal for the
// left arm and a Cartesian goal for the right arm, the trajectories go to the
// controller on ARDOP_TRAJECTORY, and the simulator's true joint angles
// (SIM_GROUND_TRUTH) must follow each plan and end at its goal, while
// ARDOP_CONTROLLER_STATUS reports the trajectory's id, rising progress and its
// completion. Then ARDOP_JOINT_TARGET moves the head, and an e-stop in the
// middle of a move stops the arm: it stands still while the controller holds,
// and a trajectory sent after the e-stop is rejected and never moves anything.
//
// Tolerances and why:
//  - tracking: a true joint may trail the plan by up to kLag_s (the
//    controller's 10 ms tick, the board's 20 ms servo frame, the servo's
//    proportional band of 1/servo_position_gain = 33 ms) and stand at most
//    kTrackTolerance_rad off the positions the plan passed through in that
//    window (pulse rounding 0.0012 rad and the arm's weight against the
//    servo's position loop);
//  - goal: within kGoalTolerance_rad of the plan's last point once settled;
//    the right hand within kPoseTolerance_m of the requested position by the
//    description's forward kinematics of the TRUE joints.
//
//   loop_test --sim --fast        (run by ctest inside tools/netns-run)
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "ardop/controller_status_t.hpp"
#include "ardop/experiments/experiment_logic.hpp"
#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/runtime/node.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments;

constexpr double kLag_s = 0.1;
constexpr double kTrackTolerance_rad = 0.03;
constexpr double kGoalTolerance_rad = 0.01;
constexpr double kPoseTolerance_m = 0.01;
constexpr double kSettle_s = 0.5;      // s after the end before the goal check
constexpr double kStartDelay_s = 0.2;  // s: start_utime ahead, so the start time is exact
constexpr double kStill_rad = 0.003;   // rad: "does not move" while the e-stop holds

int g_failures = 0;
void check(bool ok, const std::string& what) {
  std::printf("%s: %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) ++g_failures;
}

std::string fmt(const char* format, double a, double b = 0, double c = 0) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, format, a, b, c);
  return buffer;
}

struct Recorder {
  std::vector<std::string> joints;
  bool on = false;
  std::vector<int64_t> sample_utimes;   // us, of each sample
  std::vector<TrackingSample> samples;  // t_s filled in once the start is known
  int64_t watch_id = 0;                 // trajectory whose progress is recorded
  std::vector<double> progress;         // its progress in every controller status
};

// Plans with ardop-motion, executes, records the true joints and checks them.
bool plan_and_follow(Session& session, Recorder& recorder, const plan_request_t& request,
                     const std::string& what, std::vector<double>* goal_out) {
  std::string why;
  const auto answer = session.plan(request, 30.0, &why);
  check(answer && answer->error_code == plan_response_t::OK,
        what + ": ardop-motion plans it" +
            (answer ? " (" + answer->error_message + ")" : ": " + why));
  if (!answer || answer->error_code != plan_response_t::OK) return false;
  const PlannedMotion plan(answer->trajectory);
  recorder.joints = plan.joint_names();
  recorder.samples.clear();
  recorder.sample_utimes.clear();
  recorder.progress.clear();
  recorder.watch_id = answer->trajectory.trajectory_id;
  recorder.on = true;
  const Execution run =
      session.execute(answer->trajectory, plan.duration_s() + 20.0, kStartDelay_s);
  check(run.ok(), what + ": the controller completes trajectory " +
                      std::to_string(run.trajectory_id) + " (" + to_string(run.state) +
                      (run.why.empty() ? "" : ": " + run.why) + ")");
  const std::vector<double>& progress = recorder.progress;
  check(!progress.empty() && run.statuses_seen >= 3,
        what + ": ARDOP_CONTROLLER_STATUS names its trajectory_id in " +
            std::to_string(run.statuses_seen) + " statuses");
  bool rising = !progress.empty();
  for (size_t i = 1; i < progress.size(); ++i) rising = rising && progress[i] >= progress[i - 1];
  check(rising && !progress.empty() && progress.front() < 0.5 && progress.back() == 1.0,
        what + fmt(": progress rises from %.2f to %.2f", progress.empty() ? -1 : progress.front(),
                   progress.empty() ? -1 : progress.back()));
  session.pause(kSettle_s, &why);
  recorder.on = false;
  for (size_t i = 0; i < recorder.samples.size(); ++i) {
    recorder.samples[i].t_s =
        static_cast<double>(recorder.sample_utimes[i] - session.last_start_utime()) * 1e-6;
  }
  // Samples up to the end of the plan plus the lag (the settling is the goal check's).
  std::vector<TrackingSample> during;
  for (const TrackingSample& s : recorder.samples) {
    if (s.t_s <= plan.duration_s() + kLag_s) during.push_back(s);
  }
  const TrackingReport report = compare_tracking(plan, during, kLag_s);
  check(report.samples >= static_cast<int>(plan.duration_s() * 20),
        what + fmt(": %.0f ground-truth samples over the %.2f s plan", report.samples,
                   plan.duration_s()));
  check(report.max_error_rad <= kTrackTolerance_rad,
        what +
            fmt(": true joints follow the plan within %.3f rad (worst %.4f rad at t = %.2f s, ",
                kTrackTolerance_rad, report.max_error_rad, report.worst_t_s) +
            report.worst_joint + ")");
  const std::vector<double> truth = session.true_joints(plan.joint_names());
  const std::vector<double> goal = plan.goal();
  double worst = truth.empty() ? 1e9 : 0.0;
  for (size_t k = 0; k < truth.size(); ++k) worst = std::max(worst, std::fabs(truth[k] - goal[k]));
  check(worst <= kGoalTolerance_rad,
        what + fmt(": true joints end at the goal (worst %.4f rad, tolerance %.3f)", worst,
                   kGoalTolerance_rad));
  if (goal_out) *goal_out = truth;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  ExperimentArgs args = prepare_experiment(argc, argv);
  runtime::CommandLine cli("loop_test", "Closes the loop: motion -> controller -> simulator.");
  bool sim = false, fast = false;
  cli.add_flag("--sim", &sim, "start the simulated stack on an isolated bus");
  cli.add_flag("--fast", &fast, "lock-step");
  return runtime::run_process(cli, args.argc(), args.argv(), [&](runtime::Node& node) {
    SimStackOptions options;
    options.bin_dir = own_bin_dir() + "/../bin";
    options.config_path = cli.config_path();
    options.run_dir = "/tmp/ardop-loop-test-" + std::to_string(getpid());
    options.fast = fast;
    options.camera = false;
    SimStack stack(options);
    Session session(node, &stack);
    Recorder recorder;
    session.on_ground_truth([&](const sim_ground_truth_t&) {
      if (!recorder.on) return;
      const std::vector<double> q = session.true_joints(recorder.joints);
      if (q.empty()) return;
      recorder.sample_utimes.push_back(session.ground_truth()->utime);
      recorder.samples.push_back({0.0, q});
    });
    node.subscribe<controller_status_t>(runtime::channels::kControllerStatus,
                                        [&](const controller_status_t& s) {
                                          if (recorder.on && s.trajectory_id == recorder.watch_id)
                                            recorder.progress.push_back(s.trajectory_progress);
                                        });
    const auto wall_start = std::chrono::steady_clock::now();
    std::string why;
    check(session.wait_for_processes(stack.process_names(), 60.0, &why),
          "heartbeats from the simulated stack " + why);
    check(session.arm(10.0, &why), "the controller arms on the simulator's board " + why);
    if (g_failures) return 1;
    const int64_t sim_start = session.now_utime();

    // 1. A joint goal for the left arm.
    plan_request_t joints{};
    joints.arm = plan_request_t::ARM_LEFT;
    joints.goal_type = plan_request_t::GOAL_JOINTS;
    const double left_goal[6] = {0.3, -0.7, 0.9, 0.2, 0.5, -0.3};
    std::copy(left_goal, left_goal + 6, joints.joint_goal);
    joints.orientation[0] = 1;
    joints.velocity_scale = 0.6;
    plan_and_follow(session, recorder, joints, "left arm, joint goal", nullptr);

    // 2. A Cartesian goal for the right arm: the hand over the table, straight down.
    plan_request_t pose{};
    pose.arm = plan_request_t::ARM_RIGHT;
    pose.goal_type = plan_request_t::GOAL_POSITION_APPROACH;
    const Eigen::Vector3d target(0.28, -0.30, -0.62);
    for (int k = 0; k < 3; ++k) pose.position[k] = target[k];
    pose.orientation[0] = 1;
    pose.approach[2] = -1;
    pose.velocity_scale = 0.6;
    std::vector<double> right_end;
    if (plan_and_follow(session, recorder, pose, "right arm, Cartesian goal", &right_end) &&
        right_end.size() == 6) {
      const motion::ArmKinematics arm(node.robot(), ArmSide::kRight);
      motion::JointVector q;
      for (int k = 0; k < 6; ++k) q[k] = right_end[k];
      const Eigen::Vector3d reached = arm.forward(q).translation();
      check((reached - target).norm() <= kPoseTolerance_m,
            fmt("right arm, Cartesian goal: the true hand is %.4f m from the goal (tolerance %.2f)",
                (reached - target).norm(), kPoseTolerance_m));
    }

    // 3. ARDOP_JOINT_TARGET: the head.
    const bool head = session.point_head(0.3, -0.5, 10.0, &why);
    check(head, "ARDOP_JOINT_TARGET moves the head (controller estimate) " + why);
    session.pause(kSettle_s, &why);
    const std::vector<double> head_truth = session.true_joints({"head_pan", "head_tilt"});
    check(head_truth.size() == 2 && std::fabs(head_truth[0] - 0.3) < kGoalTolerance_rad &&
              std::fabs(head_truth[1] + 0.5) < kGoalTolerance_rad,
          fmt("the true head is at pan %.4f, tilt %.4f rad (goal 0.3, -0.5)",
              head_truth.empty() ? 0 : head_truth[0], head_truth.empty() ? 0 : head_truth[1]));

    // 4. E-stop in the middle of a move.
    plan_request_t back{};
    back.arm = plan_request_t::ARM_LEFT;
    back.goal_type = plan_request_t::GOAL_JOINTS;
    back.orientation[0] = 1;
    back.velocity_scale = 0.3;
    const auto answer = session.plan(back, 30.0, &why);
    check(answer && answer->error_code == plan_response_t::OK, "left arm back home: planned");
    if (answer && answer->error_code == plan_response_t::OK) {
      const std::vector<std::string> names = answer->trajectory.joint_names;
      joint_trajectory_t trajectory = answer->trajectory;
      trajectory.utime = session.now_utime();
      node.publish(runtime::channels::kTrajectory, trajectory);
      const bool halfway = session.wait_until(
          [&] {
            const auto& s = session.controller_status();
            return s && s->trajectory_id == trajectory.trajectory_id &&
                   s->trajectory_progress >= 0.4;
          },
          30.0, &why);
      check(halfway, "left arm back home: under way " + why);
      session.estop(true, "loop_test: stop in the middle of a move");
      const std::vector<double> at_stop = session.true_joints(names);
      session.pause(0.15, &why);  // the servos catch up with the held pulses
      const std::vector<double> q1 = session.true_joints(names);
      session.pause(0.3, &why);  // still inside hold_before_disarm (0.5 s)
      const std::vector<double> q2 = session.true_joints(names);
      double moved = 0, travelled = 0;
      for (size_t k = 0; k < q1.size() && k < q2.size(); ++k) {
        moved = std::max(moved, std::fabs(q2[k] - q1[k]));
        travelled = std::max(travelled, std::fabs(q1[k] - at_stop[k]));
      }
      check(!q1.empty() && moved <= kStill_rad,
            fmt("e-stop: the arm stops (moved %.4f rad while held, %.4f rad after the stop)", moved,
                travelled));
      check(session.controller_status() &&
                session.controller_status()->mode == controller_status_t::MODE_ESTOP &&
                session.controller_status()->estop_engaged,
            "e-stop: the controller reports MODE_ESTOP");
      // A trajectory sent now is rejected and moves nothing.
      const auto& before = session.controller_status();
      const int64_t rejected_before = before ? before->trajectories_rejected : 0;
      joint_trajectory_t again = answer->trajectory;
      again.trajectory_id += 1;
      for (auto& point : again.positions) {
        for (size_t k = 0; k < point.size(); ++k) point[k] = q2[k];  // from where it stands
      }
      for (auto& point : again.velocities) std::fill(point.begin(), point.end(), 0.0);
      const Execution refused = session.execute(again, 5.0);
      check(refused.state == ExecutionState::kRejected || refused.state == ExecutionState::kStopped,
            std::string("e-stop: a new trajectory is refused (") + to_string(refused.state) + ")");
      session.pause(0.5, &why);
      const auto& after = session.controller_status();
      check(after && after->trajectories_rejected > rejected_before && !after->armed &&
                after->last_reject == controller_status_t::REJECT_ESTOP,
            "e-stop: counted as rejected (REJECT_ESTOP), servos disarmed after the hold");
    }
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    const double sim_s = static_cast<double>(session.now_utime() - sim_start) * 1e-6;
    std::printf("loop_test: %.1f s simulated in %.1f s wall (%.2fx real time), %d failures\n",
                sim_s, wall_s, sim_s / wall_s, g_failures);
    const std::string problem = stack.check();
    check(problem.empty(), "every process of the stack is still running " + problem);
    stack.stop();
    return g_failures == 0 ? 0 : 1;
  });
}
