// What an experiment program does on the bus, as blocking calls with
// timeouts on the runtime clock (wall time, or the simulator's time with
// --sim-time, so a lock-step run waits in simulated seconds): wait for the
// processes, arm, point the head, plan through ardop-motion, execute through
// ardop-controller and wait for completion, read ARDOP_DETECTIONS from
// ardop-vision, change the simulated world (SIM_COMMAND, simulation only) and
// read SIM_GROUND_TRUTH (for scoring only: an experiment never perceives
// through it). The same calls work against a running stack (the real robot or
// ardop-launch sim) and against a SimStack the program started itself.
//
// Every call that waits keeps the node's loop running (so a lock-step
// program keeps answering SIM_CLOCK), gives up after its timeout, when the
// node stops (SIGINT/SIGTERM), or when a process of the stack died, and then
// says why in `*why` (one line).
//
//   Session session(node, stack ? &*stack : nullptr);
//   std::string why;
//   if (!session.wait_for_processes({"ardop-controller", "ardop-motion"}, 30, &why) ||
//       !session.arm(5, &why)) { ARDOP_LOG_ERROR("%s", why.c_str()); return 1; }
//   plan_request_t request = ...;
//   auto plan = session.plan(request, 10, &why);
//   Execution run = session.execute(plan->trajectory, 30);
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ardop/controller_status_t.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/experiments/experiment_logic.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/sim_command_t.hpp"
#include "ardop/sim_ground_truth_t.hpp"

namespace ardop::experiments {

class SimStack;

struct Execution {
  ExecutionState state = ExecutionState::kWaiting;  // kDone on success
  int64_t trajectory_id = 0;
  double progress = 0.0;    // 0..1, the last the controller reported
  int statuses_seen = 0;    // controller statuses naming this trajectory
  double duration_s = 0.0;  // s of runtime clock from the send to the end
  std::string why;          // on failure
  bool ok() const { return state == ExecutionState::kDone; }
};

class Session {
 public:
  // stack: the simulated stack this program started (its processes are
  // watched while waiting), or null for a stack running on its own.
  Session(runtime::Node& node, SimStack* stack);

  runtime::Node& node() { return node_; }
  // us, the runtime clock (simulated under --sim-time).
  int64_t now_utime() const;
  // Runs the loop until done() is true (true) or timeout_s of runtime-clock
  // time have passed, the node stops or the stack died (false, *why says which).
  bool wait_until(const std::function<bool()>& done, double timeout_s, std::string* why);
  // Lets timeout_s of runtime-clock time pass (false: stopped or the stack died).
  bool pause(double seconds, std::string* why);

  // Waits for a heartbeat from each named process (e.g. stack_process_names()).
  bool wait_for_processes(const std::vector<std::string>& names, double timeout_s,
                          std::string* why);

  // --- the controller
  // ARDOP_ARM, and waits for the controller to report itself armed and
  // holding (a fresh board status and no latched fault are its conditions).
  bool arm(double timeout_s, std::string* why);
  void disarm();
  // ARDOP_ESTOP engaged or released (a release never re-arms).
  void estop(bool engaged, const std::string& reason);
  const std::optional<controller_status_t>& controller_status() const { return status_; }
  // The controller's ARDOP_JOINT_STATE (its servo model's estimate).
  const std::optional<joint_state_t>& joint_state() const { return joint_state_; }
  // rad, the named joints from the latest joint state; empty if any is unknown.
  std::vector<double> joint_positions(const std::vector<std::string>& names) const;
  // ARDOP_JOINT_TARGET for some joints (max_velocity 0: the joint's limit),
  // then waits until the controller's estimate is within tolerance_rad of each.
  bool move_joints(const std::vector<std::string>& names, const std::vector<double>& positions_rad,
                   double tolerance_rad, double timeout_s, std::string* why);
  // The head's pan and tilt (head_pan, head_tilt), as move_joints.
  bool point_head(double pan_rad, double tilt_rad, double timeout_s, std::string* why);

  // --- ardop-motion and execution
  // Sends the request (utime and request_id are filled in) and waits for its
  // answer. Empty on timeout; an answer with an error code is returned as is.
  std::optional<plan_response_t> plan(plan_request_t request, double timeout_s, std::string* why);
  // Sends the trajectory on ARDOP_TRAJECTORY (utime = now; start_delay_s > 0
  // sets start_utime that far ahead, so its start time is known exactly) and
  // waits for the controller to complete it, reject it or stop. In simulation
  // a completed move whose arm truly stopped away from the controller's
  // estimate (compare_joints) is logged as a stall.
  Execution execute(joint_trajectory_t trajectory, double timeout_s, double start_delay_s = 0.0);
  // The runtime-clock utime at which the last execute()'d trajectory starts
  // (its start_utime, or the send time when it had none).
  int64_t last_start_utime() const { return last_start_utime_; }

  // --- ardop-vision
  // Collects the positions of `class_name` over `frames` further
  // ARDOP_DETECTIONS messages (frames without it count too) and combines
  // them; empty if it was seen in fewer than min_hits of them.
  std::optional<Sighting> observe(const std::string& class_name, int frames, int min_hits,
                                  double timeout_s, std::string* why);
  // The same with `pick` choosing the position in each frame (nullopt: not
  // seen in that frame); `what` names the object in *why.
  using DetectionPick = std::function<std::optional<Eigen::Vector3d>(const detections_t&)>;
  std::optional<Sighting> observe(const DetectionPick& pick, const std::string& what, int frames,
                                  int min_hits, double timeout_s, std::string* why);
  int64_t detections_received() const { return detections_received_; }
  const std::optional<detections_t>& last_detections() const { return detections_; }
  // Called for every ARDOP_DETECTIONS message (after the session's own bookkeeping).
  void on_detections(std::function<void(const detections_t&)> fn) {
    detections_fn_ = std::move(fn);
  }

  // --- the simulated world (ardop-sim only; never on the robot)
  void sim_command(sim_command_t command);
  // ACTION_MOVE of an object to a position (orientation identity).
  void move_object(const std::string& name, const Eigen::Vector3d& position_m);
  // ACTION_SNAPSHOT: ardop-sim writes its PNGs (it needs --snapshot DIR).
  void snapshot();
  // The latest SIM_GROUND_TRUTH: FOR SCORING ONLY.
  const std::optional<sim_ground_truth_t>& ground_truth() const { return truth_; }
  // Waits for a ground truth newer than now (so it reflects what was just done).
  bool fresh_ground_truth(double timeout_s, std::string* why);
  // m, an object's true position (scoring only); empty if unknown.
  std::optional<Eigen::Vector3d> true_position(const std::string& object) const;
  // rad, true joint angles (scoring and tests only); empty if any is unknown.
  std::vector<double> true_joints(const std::vector<std::string>& names) const;
  // Called for every SIM_GROUND_TRUTH message.
  void on_ground_truth(std::function<void(const sim_ground_truth_t&)> fn) {
    truth_fn_ = std::move(fn);
  }

 private:
  void warn_if_stalled() const;
  std::string stack_problem();

  runtime::Node& node_;
  SimStack* stack_;
  HeartbeatRoster roster_;
  std::optional<controller_status_t> status_;
  std::optional<joint_state_t> joint_state_;
  std::optional<detections_t> detections_;
  std::optional<sim_ground_truth_t> truth_;
  std::optional<plan_response_t> answer_;
  int64_t waiting_for_request_ = 0;
  int64_t next_id_;
  int64_t detections_received_ = 0;
  int64_t last_start_utime_ = 0;
  std::function<void(const controller_status_t&)> status_fn_;
  std::function<void(const detections_t&)> detections_fn_;
  std::function<void(const sim_ground_truth_t&)> truth_fn_;
};

}  // namespace ardop::experiments
