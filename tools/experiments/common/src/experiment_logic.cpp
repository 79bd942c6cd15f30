// The experiments' pure logic (experiment_logic.hpp).
#include "ardop/experiments/experiment_logic.hpp"

#include <algorithm>
#include <cmath>

namespace ardop::experiments {
namespace {

constexpr const char* kPtyPlaceholder = "@sim-pty";
// Sampling step of the plan inside a lag window, s.
constexpr double kLagWindowStep_s = 0.001;

std::string number_text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", value);
  return buffer;
}

}  // namespace

const char* pty_placeholder() {
  return kPtyPlaceholder;
}

std::vector<std::string> lockstep_participants(const SimStackOptions& options) {
  std::vector<std::string> names{"ardop-controller"};
  if (options.camera) names.push_back("ardop-vision");
  return names;
}

std::vector<std::string> stack_process_names(const SimStackOptions& options) {
  std::vector<std::string> names{"ardop-sim", "ardop-controller"};
  if (options.motion) names.push_back("ardop-motion");
  if (options.camera) names.push_back("ardop-vision");
  return names;
}

std::vector<ProcessCommand> sim_stack_commands(const SimStackOptions& o) {
  std::vector<ProcessCommand> commands;
  auto log_of = [&](const std::string& name) { return o.run_dir + "/" + name + ".log"; };
  auto common = [&](std::vector<std::string>& argv) {
    if (!o.config_path.empty()) {
      argv.push_back("--config");
      argv.push_back(o.config_path);
    }
    if (o.fast && argv[0].find("ardop-sim") == std::string::npos) argv.push_back("--sim-time");
  };
  if (!o.record_path.empty()) {
    commands.push_back(
        {"lcm-logger", {"lcm-logger", "--quiet", o.record_path}, log_of("lcm-logger")});
  }
  {
    std::vector<std::string> argv{o.bin_dir + "/ardop-sim", "--pty-link", o.run_dir + "/servo.pty",
                                  "--seed", std::to_string(o.seed)};
    common(argv);
    if (o.fast) {
      std::string participants;
      for (const std::string& name : lockstep_participants(o)) {
        participants += (participants.empty() ? "" : ",") + name;
      }
      argv.insert(argv.end(), {"--fast", "--participants", participants, "--sync-timeout",
                               number_text(o.sync_timeout_s)});
    }
    if (!o.camera) argv.push_back("--no-camera");
    if (o.camera && o.exact_depth) argv.push_back("--exact-depth");
    if (o.camera && o.camera_rate_hz > 0) {
      argv.insert(argv.end(), {"--camera-rate", number_text(o.camera_rate_hz)});
    }
    if (!o.scene.empty()) argv.insert(argv.end(), {"--scene", o.scene});
    if (!o.objects.empty()) argv.insert(argv.end(), {"--objects", o.objects});
    if (!o.snapshot_dir.empty()) argv.insert(argv.end(), {"--snapshot", o.snapshot_dir});
    commands.push_back({"ardop-sim", argv, log_of("ardop-sim")});
  }
  {
    std::vector<std::string> argv{o.bin_dir + "/ardop-controller", "--port", kPtyPlaceholder,
                                  "--no-realtime"};
    common(argv);
    if (!o.controller_config_path.empty())
      argv.insert(argv.end(), {"--controller-config", o.controller_config_path});
    commands.push_back({"ardop-controller", argv, log_of("ardop-controller")});
  }
  if (o.motion) {
    std::vector<std::string> argv{o.bin_dir + "/ardop-motion"};
    common(argv);
    commands.push_back({"ardop-motion", argv, log_of("ardop-motion")});
  }
  if (o.camera) {
    std::vector<std::string> argv{o.bin_dir + "/ardop-vision"};
    common(argv);
    commands.push_back({"ardop-vision", argv, log_of("ardop-vision")});
  }
  return commands;
}

// ---------------------------------------------------------------------------

const char* to_string(ExecutionState state) {
  switch (state) {
    case ExecutionState::kWaiting:
      return "waiting for the controller";
    case ExecutionState::kFollowing:
      return "following";
    case ExecutionState::kDone:
      return "done";
    case ExecutionState::kRejected:
      return "rejected by the controller";
    case ExecutionState::kStopped:
      return "stopped (e-stop, fault or disarm)";
    case ExecutionState::kSuperseded:
      return "superseded by another trajectory";
  }
  return "?";
}

ExecutionTracker::ExecutionTracker(int64_t id, int64_t sent_utime,
                                   const controller_status_t* baseline)
    : id_(id),
      sent_utime_(sent_utime),
      rejected_before_(baseline ? baseline->trajectories_rejected : 0) {}

ExecutionState ExecutionTracker::on_status(const controller_status_t& s) {
  if (finished()) return state_;
  if (s.utime < sent_utime_) return state_;  // from before the send
  const bool ours = s.trajectory_id == id_;
  if (ours) {
    seen_ = true;
    ++statuses_;
    progress_ = std::clamp(s.trajectory_progress, 0.0, 1.0);
  }
  if (s.mode == controller_status_t::MODE_ESTOP || s.mode == controller_status_t::MODE_FAULT ||
      s.mode == controller_status_t::MODE_DISARMED) {
    // A rejection that came first is the better explanation.
    state_ = !seen_ && s.trajectories_rejected > rejected_before_ ? ExecutionState::kRejected
                                                                  : ExecutionState::kStopped;
    why_ = s.fault_text;
    return state_;
  }
  if (ours) {
    state_ = progress_ >= 1.0 && s.mode == controller_status_t::MODE_HOLDING
                 ? ExecutionState::kDone
                 : ExecutionState::kFollowing;
    return state_;
  }
  if (seen_) {
    state_ = ExecutionState::kSuperseded;
    why_ = "trajectory " + std::to_string(s.trajectory_id) + " took over";
  } else if (s.trajectories_rejected > rejected_before_) {
    state_ = ExecutionState::kRejected;
    why_ = s.fault_text;
  }
  return state_;
}

// ---------------------------------------------------------------------------

void HeartbeatRoster::on_heartbeat(const std::string& process, int8_t state, int64_t now_utime) {
  seen_[process] = {now_utime, state};
}

std::vector<std::string> HeartbeatRoster::missing(const std::vector<std::string>& wanted,
                                                  int64_t now_utime, double max_age_s) const {
  std::vector<std::string> out;
  for (const std::string& name : wanted) {
    const auto it = seen_.find(name);
    if (it == seen_.end() || static_cast<double>(now_utime - it->second.utime) * 1e-6 > max_age_s) {
      out.push_back(name);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------

Sighting combine_detections(const std::vector<Eigen::Vector3d>& positions) {
  Sighting s;
  s.count = static_cast<int>(positions.size());
  if (positions.empty()) return s;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> values;
    values.reserve(positions.size());
    for (const Eigen::Vector3d& p : positions) values.push_back(p[axis]);
    std::sort(values.begin(), values.end());
    const size_t n = values.size();
    s.position_m[axis] = n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  }
  for (const Eigen::Vector3d& p : positions) {
    s.spread_m = std::max(s.spread_m, (p - s.position_m).norm());
  }
  return s;
}

// ---------------------------------------------------------------------------

PlannedMotion::PlannedMotion(const joint_trajectory_t& t)
    : names_(t.joint_names),
      times_(t.time_from_start),
      positions_(t.positions),
      velocities_(t.velocities) {}

double PlannedMotion::duration_s() const {
  return times_.empty() ? 0.0 : times_.back();
}

std::vector<double> PlannedMotion::goal() const {
  return positions_.empty() ? std::vector<double>(names_.size(), 0.0) : positions_.back();
}

double PlannedMotion::position(size_t k, double t_s) const {
  if (times_.empty()) return 0.0;
  if (t_s <= times_.front()) return positions_.front()[k];
  if (t_s >= times_.back()) return positions_.back()[k];
  const size_t i =
      static_cast<size_t>(std::upper_bound(times_.begin(), times_.end(), t_s) - times_.begin()) - 1;
  const double h = times_[i + 1] - times_[i];
  const double s = (t_s - times_[i]) / h;
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s;
  const double h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
  return h00 * positions_[i][k] + h10 * h * velocities_[i][k] + h01 * positions_[i + 1][k] +
         h11 * h * velocities_[i + 1][k];
}

TrackingReport compare_tracking(const PlannedMotion& plan,
                                const std::vector<TrackingSample>& samples, double lag_s) {
  TrackingReport report;
  const size_t joints = plan.joint_names().size();
  for (const TrackingSample& sample : samples) {
    ++report.samples;
    for (size_t k = 0; k < joints && k < sample.joints_rad.size(); ++k) {
      double lo = plan.position(k, sample.t_s), hi = lo;
      for (double tau = sample.t_s - lag_s; tau < sample.t_s; tau += kLagWindowStep_s) {
        const double p = plan.position(k, tau);
        lo = std::min(lo, p);
        hi = std::max(hi, p);
      }
      const double q = sample.joints_rad[k];
      const double error = q < lo ? lo - q : (q > hi ? q - hi : 0.0);
      if (error > report.max_error_rad) {
        report.max_error_rad = error;
        report.worst_joint = plan.joint_names()[k];
        report.worst_t_s = sample.t_s;
      }
    }
  }
  return report;
}

std::optional<Eigen::Isometry3d> object_pose(const sim_ground_truth_t& truth,
                                             const std::string& name) {
  for (int i = 0; i < truth.num_objects; ++i) {
    if (truth.object_name[i] != name) continue;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    const auto& q = truth.object_orientation[i];
    pose.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(truth.object_position[i][0], truth.object_position[i][1],
                                         truth.object_position[i][2]);
    return pose;
  }
  return std::nullopt;
}

JointDisagreement compare_joints(const sim_ground_truth_t& truth, const joint_state_t& estimate,
                                 const std::vector<std::string>& joints) {
  JointDisagreement worst;
  const size_t true_count =
      std::min(static_cast<size_t>(std::max(truth.num_joints, 0)),
               std::min(truth.joint_name.size(), truth.joint_position.size()));
  const size_t estimate_count = std::min(static_cast<size_t>(std::max(estimate.num_joints, 0)),
                                         std::min(estimate.name.size(), estimate.position.size()));
  for (size_t i = 0; i < true_count; ++i) {
    const std::string& name = truth.joint_name[i];
    if (std::find(joints.begin(), joints.end(), name) == joints.end()) continue;
    for (size_t j = 0; j < estimate_count; ++j) {
      if (estimate.name[j] != name) continue;
      const double d = std::fabs(truth.joint_position[i] - estimate.position[j]);
      if (std::isfinite(d) && (worst.joint.empty() || d > worst.max_rad)) {
        worst = {d, name, truth.joint_position[i], estimate.position[j]};
      }
    }
  }
  return worst;
}

}  // namespace ardop::experiments
