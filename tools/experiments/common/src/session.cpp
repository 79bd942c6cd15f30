// An experiment's bus calls (session.hpp): thin I/O around experiment_logic.
#include "ardop/experiments/session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "ardop/arm_request_t.hpp"
#include "ardop/estop_t.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/heartbeat_t.hpp"
#include "ardop/joint_target_t.hpp"

namespace ardop::experiments {
namespace {

namespace channels = runtime::channels;
using SteadyClock = std::chrono::steady_clock;

// How often the stack's processes are checked while waiting, s of wall time.
constexpr double kStackCheckPeriod_s = 0.2;
// A heartbeat older than this does not count as alive, s.
constexpr double kHeartbeatMaxAge_s = 3.0;
// Simulated time can stall (a process being debugged, a starved machine): a
// wait on it also ends after this much wall time plus this many wall seconds
// per simulated second of timeout, so nothing waits forever.
constexpr double kWallSlack_s = 60.0;
constexpr double kWallPerSimSecond = 20.0;
// Re-sent ARDOP_ARM while waiting for the controller to arm, s.
constexpr double kArmResend_s = 1.0;

void set(std::string* why, const std::string& text) {
  if (why) *why = text;
}

}  // namespace

Session::Session(runtime::Node& node, SimStack* stack)
    : node_(node), stack_(stack), next_id_(runtime::wall_utime()) {
  node_.subscribe<heartbeat_t>(channels::kHealth, [this](const heartbeat_t& beat) {
    roster_.on_heartbeat(beat.process, beat.state, runtime::wall_utime());
  });
  node_.subscribe<controller_status_t>(channels::kControllerStatus,
                                       [this](const controller_status_t& s) {
                                         status_ = s;
                                         if (status_fn_) status_fn_(s);
                                       });
  node_.subscribe<joint_state_t>(channels::kJointState,
                                 [this](const joint_state_t& s) { joint_state_ = s; });
  node_.subscribe<plan_response_t>(channels::kPlanResponse, [this](const plan_response_t& r) {
    if (waiting_for_request_ != 0 && r.request_id == waiting_for_request_) answer_ = r;
  });
  node_.subscribe<detections_t>(channels::kDetections, [this](const detections_t& d) {
    detections_ = d;
    ++detections_received_;
    if (detections_fn_) detections_fn_(d);
  });
  node_.subscribe<sim_ground_truth_t>(channels::kSimGroundTruth,
                                      [this](const sim_ground_truth_t& t) {
                                        truth_ = t;
                                        if (truth_fn_) truth_fn_(t);
                                      });
}

int64_t Session::now_utime() const {
  return runtime::runtime_clock().now_utime();
}

std::string Session::stack_problem() {
  return stack_ ? stack_->check() : std::string();
}

bool Session::wait_until(const std::function<bool()>& done, double timeout_s, std::string* why) {
  const auto wall_start = SteadyClock::now();
  const double wall_limit_s = runtime::runtime_clock().simulated()
                                  ? kWallSlack_s + kWallPerSimSecond * timeout_s
                                  : timeout_s;
  auto last_check = wall_start;
  int64_t start_utime = runtime::runtime_clock().has_time() ? now_utime() : 0;
  for (;;) {
    if (done()) return true;
    if (node_.stopping()) {
      set(why, "interrupted");
      return false;
    }
    const auto wall_now = SteadyClock::now();
    if (std::chrono::duration<double>(wall_now - last_check).count() >= kStackCheckPeriod_s) {
      last_check = wall_now;
      const std::string problem = stack_problem();
      if (!problem.empty()) {
        set(why, problem);
        return false;
      }
    }
    if (start_utime == 0 && runtime::runtime_clock().has_time()) start_utime = now_utime();
    const bool timed_out =
        (start_utime != 0 && static_cast<double>(now_utime() - start_utime) * 1e-6 > timeout_s) ||
        std::chrono::duration<double>(wall_now - wall_start).count() > wall_limit_s;
    if (timed_out) {
      char text[160];
      std::snprintf(text, sizeof text, "timed out after %.1f s%s", timeout_s,
                    runtime::runtime_clock().simulated() ? " (simulated time)" : "");
      set(why, text);
      return false;
    }
    node_.spin_once(0.01);
  }
}

bool Session::pause(double seconds, std::string* why) {
  std::string ignored;
  const bool stopped = wait_until([] { return false; }, seconds, &ignored);
  (void)stopped;
  if (node_.stopping()) {
    set(why, "interrupted");
    return false;
  }
  const std::string problem = stack_problem();
  if (!problem.empty()) {
    set(why, problem);
    return false;
  }
  return true;
}

bool Session::wait_for_processes(const std::vector<std::string>& names, double timeout_s,
                                 std::string* why) {
  const bool ok = wait_until(
      [&] { return roster_.missing(names, runtime::wall_utime(), kHeartbeatMaxAge_s).empty(); },
      timeout_s, why);
  if (!ok && why && why->rfind("timed out", 0) == 0) {
    std::string list;
    for (const std::string& name :
         roster_.missing(names, runtime::wall_utime(), kHeartbeatMaxAge_s))
      list += (list.empty() ? "" : ", ") + name;
    *why = "no heartbeat from " + list + " (" + *why + ")";
  }
  return ok;
}

bool Session::arm(double timeout_s, std::string* why) {
  int64_t last_sent = 0;
  auto send = [&] {
    arm_request_t request;
    request.utime = now_utime();
    request.arm = true;
    request.source = node_.name();
    node_.publish(channels::kArm, request);
    last_sent = runtime::wall_utime();
  };
  const bool ok = wait_until(
      [&] {
        if (status_ && status_->armed &&
            (status_->mode == controller_status_t::MODE_HOLDING ||
             status_->mode == controller_status_t::MODE_FOLLOWING)) {
          return true;
        }
        if (runtime::runtime_clock().has_time() &&
            (last_sent == 0 || (runtime::wall_utime() - last_sent) * 1e-6 > kArmResend_s)) {
          send();
        }
        return false;
      },
      timeout_s, why);
  if (!ok && why && status_) {
    *why += "; the controller says: mode " + std::to_string(status_->mode) + ", link " +
            std::to_string(status_->link_state) +
            (status_->fault_text.empty() ? "" : ", " + status_->fault_text);
  }
  return ok;
}

void Session::disarm() {
  arm_request_t request;
  request.utime = now_utime();
  request.arm = false;
  request.source = node_.name();
  node_.publish(channels::kArm, request);
}

void Session::estop(bool engaged, const std::string& reason) {
  estop_t msg;
  msg.utime = now_utime();
  msg.engaged = engaged;
  msg.source = node_.name();
  msg.reason = reason;
  node_.publish(channels::kEstop, msg);
}

std::vector<double> Session::joint_positions(const std::vector<std::string>& names) const {
  std::vector<double> out;
  if (!joint_state_) return out;
  for (const std::string& name : names) {
    const auto it = std::find(joint_state_->name.begin(), joint_state_->name.end(), name);
    if (it == joint_state_->name.end()) return {};
    out.push_back(joint_state_->position[static_cast<size_t>(it - joint_state_->name.begin())]);
  }
  return out;
}

bool Session::move_joints(const std::vector<std::string>& names,
                          const std::vector<double>& positions, double tolerance_rad,
                          double timeout_s, std::string* why) {
  joint_target_t target;
  target.utime = now_utime();
  target.num_joints = static_cast<int32_t>(names.size());
  target.name = names;
  target.position = positions;
  target.max_velocity.assign(names.size(), 0.0);
  const int64_t rejected_before = status_ ? status_->targets_rejected : 0;
  const int64_t sent = now_utime();
  node_.publish(channels::kJointTarget, target);
  bool rejected = false;
  const bool ok = wait_until(
      [&] {
        if (status_ && status_->utime >= sent && status_->targets_rejected > rejected_before) {
          rejected = true;
          return true;
        }
        const std::vector<double> now = joint_positions(names);
        if (now.size() != names.size()) return false;
        for (size_t k = 0; k < names.size(); ++k) {
          if (std::fabs(now[k] - positions[k]) > tolerance_rad) return false;
        }
        return true;
      },
      timeout_s, why);
  if (rejected) {
    set(why, "the controller rejected the joint target: " + status_->fault_text);
    return false;
  }
  return ok;
}

bool Session::point_head(double pan_rad, double tilt_rad, double timeout_s, std::string* why) {
  return move_joints({"head_pan", "head_tilt"}, {pan_rad, tilt_rad}, 0.01, timeout_s, why);
}

std::optional<plan_response_t> Session::plan(plan_request_t request, double timeout_s,
                                             std::string* why) {
  request.utime = now_utime();
  request.request_id = ++next_id_;
  answer_.reset();
  waiting_for_request_ = request.request_id;
  node_.publish(channels::kPlanRequest, request);
  const bool ok = wait_until([&] { return answer_.has_value(); }, timeout_s, why);
  waiting_for_request_ = 0;
  if (!ok) {
    if (why) *why = "no answer from ardop-motion: " + *why;
    return std::nullopt;
  }
  return answer_;
}

Execution Session::execute(joint_trajectory_t trajectory, double timeout_s, double start_delay_s) {
  Execution result;
  if (trajectory.trajectory_id == 0) trajectory.trajectory_id = ++next_id_;
  result.trajectory_id = trajectory.trajectory_id;
  const int64_t sent = now_utime();
  trajectory.utime = sent;
  trajectory.start_utime =
      start_delay_s > 0 ? sent + static_cast<int64_t>(std::llround(start_delay_s * 1e6)) : 0;
  last_start_utime_ = trajectory.start_utime != 0 ? trajectory.start_utime : sent;
  ExecutionTracker tracker(trajectory.trajectory_id, sent, status_ ? &*status_ : nullptr);
  status_fn_ = [&](const controller_status_t& s) { tracker.on_status(s); };
  node_.publish(channels::kTrajectory, trajectory);
  std::string why;
  const bool finished = wait_until([&] { return tracker.finished(); }, timeout_s, &why);
  status_fn_ = nullptr;
  result.state = tracker.state();
  result.progress = tracker.progress();
  result.statuses_seen = tracker.statuses_seen();
  result.duration_s = static_cast<double>(now_utime() - sent) * 1e-6;
  if (finished) {
    result.why = tracker.why();
  } else {
    char text[160];
    std::snprintf(text, sizeof text, " at progress %.3f (controller mode %d, trajectory %lld)",
                  tracker.progress(), status_ ? status_->mode : -1,
                  static_cast<long long>(status_ ? status_->trajectory_id : 0));
    result.why = why + text;
  }
  if (result.ok()) warn_if_stalled();
  return result;
}

// rad between a true arm joint and the controller's estimate after a move:
// more than the servo's proportional band and a tick of lag.
constexpr double kStallWarn_rad = 0.05;

void Session::warn_if_stalled() const {
  // Simulation only, and only a truth of the move's end (lock-step: the same tick).
  if (!truth_ || !joint_state_ || now_utime() - truth_->utime > 100'000) return;
  const RobotDescription& robot = node_.robot();
  for (ArmSide side : {ArmSide::kLeft, ArmSide::kRight}) {
    std::vector<std::string> arm;
    for (int id : robot.arm(side).joint_ids) arm.push_back(robot.joints[id].name);
    const JointDisagreement off = compare_joints(*truth_, *joint_state_, arm);
    if (off.max_rad > kStallWarn_rad) {
      ARDOP_LOG_WARN(
          "after a move: %s is truly at %.3f rad, the controller's estimate %.3f: the arm stalled "
          "against something (the simulator's truth; the servos report no position)",
          off.joint.c_str(), off.true_rad, off.estimate_rad);
    }
  }
}

std::optional<Sighting> Session::observe(const std::string& class_name, int frames, int min_hits,
                                         double timeout_s, std::string* why) {
  // The most confident detection of the class in each frame.
  const DetectionPick pick = [&](const detections_t& d) -> std::optional<Eigen::Vector3d> {
    int best = -1;
    for (int i = 0; i < d.num_detections; ++i) {
      if (d.class_name[i] == class_name && (best < 0 || d.confidence[i] > d.confidence[best])) {
        best = i;
      }
    }
    if (best < 0) return std::nullopt;
    return Eigen::Vector3d(d.position[best][0], d.position[best][1], d.position[best][2]);
  };
  return observe(pick, class_name, frames, min_hits, timeout_s, why);
}

std::optional<Sighting> Session::observe(const DetectionPick& pick, const std::string& what,
                                         int frames, int min_hits, double timeout_s,
                                         std::string* why) {
  std::vector<Eigen::Vector3d> positions;
  int seen = 0;
  // Only frames captured from now on: in real time, detections of frames taken
  // while the head was still on its way arrive after it has settled.
  const int64_t since_utime = now_utime();
  auto previous = detections_fn_;
  detections_fn_ = [&](const detections_t& d) {
    if (previous) previous(d);
    if (d.utime < since_utime) return;
    ++seen;
    if (const auto p = pick(d)) positions.push_back(*p);
  };
  const bool ok = wait_until([&] { return seen >= frames; }, timeout_s, why);
  detections_fn_ = previous;
  if (!ok) {
    if (why) {
      *why = "ARDOP_DETECTIONS: " + std::to_string(seen) + " of " + std::to_string(frames) +
             " frames from ardop-vision (" + *why + ")";
    }
    return std::nullopt;
  }
  if (static_cast<int>(positions.size()) < min_hits) {
    set(why, "ardop-vision saw no " + what + " in " + std::to_string(seen - positions.size()) +
                 " of " + std::to_string(seen) + " frames");
    return std::nullopt;
  }
  return combine_detections(positions);
}

void Session::sim_command(sim_command_t command) {
  command.utime = now_utime();
  if (command.orientation[0] == 0 && command.orientation[1] == 0 && command.orientation[2] == 0 &&
      command.orientation[3] == 0) {
    command.orientation[0] = 1.0;
  }
  node_.publish(channels::kSimCommand, command);
}

void Session::move_object(const std::string& name, const Eigen::Vector3d& position) {
  sim_command_t command{};
  command.action = sim_command_t::ACTION_MOVE;
  command.name = name;
  for (int k = 0; k < 3; ++k) command.position[k] = position[k];
  command.orientation[0] = 1.0;
  sim_command(command);
}

void Session::snapshot() {
  sim_command_t command{};
  command.action = sim_command_t::ACTION_SNAPSHOT;
  command.name = "snapshot";
  sim_command(command);
}

bool Session::fresh_ground_truth(double timeout_s, std::string* why) {
  const int64_t after = now_utime();
  return wait_until([&] { return truth_ && truth_->utime > after; }, timeout_s, why);
}

std::optional<Eigen::Vector3d> Session::true_position(const std::string& object) const {
  if (!truth_) return std::nullopt;
  const std::optional<Eigen::Isometry3d> pose = object_pose(*truth_, object);
  if (!pose) return std::nullopt;
  return pose->translation();
}

std::vector<double> Session::true_joints(const std::vector<std::string>& names) const {
  std::vector<double> out;
  if (!truth_) return out;
  for (const std::string& name : names) {
    const auto it = std::find(truth_->joint_name.begin(), truth_->joint_name.end(), name);
    if (it == truth_->joint_name.end()) return {};
    out.push_back(truth_->joint_position[static_cast<size_t>(it - truth_->joint_name.begin())]);
  }
  return out;
}

}  // namespace ardop::experiments
