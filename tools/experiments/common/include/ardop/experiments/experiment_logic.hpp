// The pure logic shared by the experiment programs (ardop-pick-place,
// ardop-tictactoe, ardop-localize) and the end-to-end loop test: what a
// simulated stack runs, how an execution on ardop-controller is judged from
// ARDOP_CONTROLLER_STATUS, which processes are alive from ARDOP_HEALTH, how
// several detections of one object become one sighting, and how the true
// joint angles of the simulator compare with a planned trajectory. No I/O, no
// clock: the I/O side is session.hpp (Session) and sim_stack.hpp (SimStack).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "ardop/controller_status_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/sim_ground_truth_t.hpp"

namespace ardop::experiments {

// ---------------------------------------------------------------------------
// The simulated stack: which processes, with which arguments.

struct SimStackOptions {
  std::string bin_dir;           // directory of the ardop-* binaries (build/bin)
  std::string config_path;       // robot description (--config), "" = the processes' default
  std::string run_dir;           // the run's directory: process logs, the pty link
  bool fast = false;             // lock-step (ardop-sim --fast, everyone else --sim-time)
  bool camera = true;            // false: ardop-sim --no-camera and no ardop-vision
  double camera_rate_hz = 0;     // Hz of the simulated Kinect, 0 = the description's rate
  std::string scene;             // ardop-sim --scene FILE, "" = none
  std::string objects;           // ardop-sim --objects TEXT, "" = none
  std::string snapshot_dir;      // ardop-sim --snapshot DIR, "" = none
  int seed = 1;                  // ardop-sim --seed (depth noise)
  bool exact_depth = false;      // ardop-sim --exact-depth: the depth noise model off
  bool motion = true;            // run ardop-motion
  std::string record_path;       // lcm-logger writes the whole bus here, "" = not recorded
  double sync_timeout_s = 30.0;  // s, ardop-sim --sync-timeout (a stalled participant)
  // ardop-controller --controller-config FILE, "" = its default
  // (controller.yaml next to the description), in lock-step too: there the
  // controller waits for its board's replies before each SIM_SYNC, so the
  // robot's link timings hold however loaded the machine is.
  std::string controller_config_path;
};

struct ProcessCommand {
  std::string name;               // e.g. "ardop-sim", "lcm-logger"
  std::vector<std::string> argv;  // argv[0] is the program's path
  std::string log_path;           // its stdout and stderr go here
};

// The processes of a simulated stack in start order: lcm-logger (if
// recording), ardop-sim, ardop-controller (its --port is filled in once the
// simulator made its pty: `pty_placeholder()`), ardop-motion, ardop-vision.
std::vector<ProcessCommand> sim_stack_commands(const SimStackOptions& options);
// The argument of ardop-controller's --port that stands for the simulator's pty.
const char* pty_placeholder();
// The process names ardop-sim --participants waits for in lock-step (the
// controller, and vision when the camera is on); every other --sim-time
// process joins by its first SIM_SYNC.
std::vector<std::string> lockstep_participants(const SimStackOptions& options);
// The ardop-* processes the stack runs (what Session::wait_for_processes waits for).
std::vector<std::string> stack_process_names(const SimStackOptions& options);

// ---------------------------------------------------------------------------
// One trajectory's execution, judged from ARDOP_CONTROLLER_STATUS.

enum class ExecutionState {
  kWaiting,     // sent, the controller has not reported it yet
  kFollowing,   // the controller reports it as its trajectory, progress < 1
  kDone,        // progress 1 and the controller holding: the motion is complete
  kRejected,    // the controller counted a rejection and never took it up
  kStopped,     // e-stop, fault or disarm while it ran
  kSuperseded,  // another trajectory took over before it completed
};
const char* to_string(ExecutionState state);

class ExecutionTracker {
 public:
  // `id` was sent at sent_utime; `baseline` is the latest status before it
  // was sent (its rejection counter is the reference), if any.
  ExecutionTracker(int64_t id, int64_t sent_utime, const controller_status_t* baseline);
  // Every status that arrives after the send; returns the state so far. A
  // final state (done, rejected, stopped, superseded) never changes again.
  ExecutionState on_status(const controller_status_t& status);
  ExecutionState state() const { return state_; }
  bool finished() const {
    return state_ != ExecutionState::kWaiting && state_ != ExecutionState::kFollowing;
  }
  double progress() const { return progress_; }    // 0..1, the latest reported
  int statuses_seen() const { return statuses_; }  // with this id as the trajectory
  const std::string& why() const { return why_; }  // the controller's text on failure

 private:
  int64_t id_;
  int64_t sent_utime_;
  int64_t rejected_before_;
  bool seen_ = false;
  ExecutionState state_ = ExecutionState::kWaiting;
  double progress_ = 0.0;
  int statuses_ = 0;
  std::string why_;
};

// ---------------------------------------------------------------------------
// Which processes are alive, from their heartbeats.

class HeartbeatRoster {
 public:
  // A heartbeat of `process` at time now_utime (of the caller's clock).
  void on_heartbeat(const std::string& process, int8_t state, int64_t now_utime);
  // The names of `wanted` not heard within max_age_s before now_utime (never heard: missing).
  std::vector<std::string> missing(const std::vector<std::string>& wanted, int64_t now_utime,
                                   double max_age_s) const;

 private:
  struct Seen {
    int64_t utime;
    int8_t state;
  };
  std::map<std::string, Seen> seen_;
};

// ---------------------------------------------------------------------------
// Several detections of one object become one sighting: the per-axis median
// (robust to a frame whose blob caught the gripper) and the spread.

struct Sighting {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // m, base frame, per-axis median
  double spread_m = 0.0;  // m, the largest distance of a detection from the median
  int count = 0;          // detections combined
};
// Empty positions give count 0.
Sighting combine_detections(const std::vector<Eigen::Vector3d>& positions_m);

// ---------------------------------------------------------------------------
// The true joints against a planned trajectory.

// A joint_trajectory_t as a function of time: cubic Hermite, as the message
// defines and the controller follows (services/motion sample()); before the
// first point the first, after the last the last.
class PlannedMotion {
 public:
  explicit PlannedMotion(const joint_trajectory_t& trajectory);
  double duration_s() const;
  const std::vector<std::string>& joint_names() const { return names_; }
  // rad, joint k (in joint_names() order) at t_s from the start.
  double position(size_t k, double t_s) const;
  std::vector<double> goal() const;  // rad, the last point

 private:
  std::vector<std::string> names_;
  std::vector<double> times_;
  std::vector<std::vector<double>> positions_, velocities_;
};

struct TrackingSample {
  double t_s;                      // s from the trajectory's start
  std::vector<double> joints_rad;  // rad, true angles in joint_names() order
};

struct TrackingReport {
  // rad, the largest distance over samples and joints of a true angle from
  // the planned positions the joint passed through in [t - lag, t] (the servo
  // lags, never leads); and the joint and time where it happened.
  double max_error_rad = 0.0;
  std::string worst_joint;
  double worst_t_s = 0.0;
  int samples = 0;
};
// lag_s: how far the true joint may trail the plan (controller tick, servo
// frame and the servo's proportional band, see tests/experiments).
TrackingReport compare_tracking(const PlannedMotion& plan,
                                const std::vector<TrackingSample>& samples, double lag_s);

// The pose (base frame) of the named object in a SIM_GROUND_TRUTH message, for
// scoring only; nullopt when the message does not have it.
std::optional<Eigen::Isometry3d> object_pose(const sim_ground_truth_t& truth,
                                             const std::string& name);

// The true joints against the controller's estimate. The hobby servos report
// no position: ardop-controller's ARDOP_JOINT_STATE is a model of them, which
// goes on moving when an arm stalls against something; in simulation the
// truth shows it (vision's self-filter, at the estimate, would then map the
// stalled arm as an obstacle).
struct JointDisagreement {
  double max_rad = 0.0;  // the largest |true - estimate|
  std::string joint;     // where ("" if no joint is in both)
  double true_rad = 0.0, estimate_rad = 0.0;
};
// Over the named joints (e.g. one arm's six, from the robot description)
// present in both messages.
JointDisagreement compare_joints(const sim_ground_truth_t& truth, const joint_state_t& estimate,
                                 const std::vector<std::string>& joints);

}  // namespace ardop::experiments
