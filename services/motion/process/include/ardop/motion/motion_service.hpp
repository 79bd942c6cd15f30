// The bridge between the bus and the motion libraries: what ardop-motion does
// with each message, as plain functions from decoded messages to the
// messages it answers with. Keeps the latest joint state (seeds and start
// states) and the latest OctoMap (obstacles). Never throws on input: every
// malformed or impossible request gets an error response with a code and one
// human line. Reads no clock: the caller gives the time (utime) that stamps
// the answers; compute times are the libraries' own (planning_time_s) or
// measured by the caller (solve_time_s). The process (ardop_motion_main.cpp)
// only adds the LCM wiring.
#pragma once

#include <memory>
#include <string>

#include "ardop/description.hpp"
#include "ardop/ik_request_t.hpp"
#include "ardop/ik_response_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/cartesian_line.hpp"
#include "ardop/motion/planner.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"

namespace ardop::motion {

struct MotionServiceParams {
  PlannerParams planner;
};

class MotionService {
 public:
  // Throws DescriptionError if the body shapes are malformed.
  MotionService(const RobotDescription& robot, const RobotBody& body,
                MotionServiceParams params = {});

  void on_joint_state(const joint_state_t& msg);
  // Replaces the obstacles (built at the next plan); false (and the reason)
  // if the map cannot be read, and the previous map stays.
  bool on_octomap(const octomap_t& msg, std::string& error);

  // utime: microseconds, the time of the answer (and of its trajectory).
  // solve_time_s is left 0 for the caller to fill.
  ik_response_t answer_ik(const ik_request_t& request, int64_t utime) const;
  // publish_trajectory: set when the plan succeeded and the request asked to execute.
  plan_response_t answer_plan(const plan_request_t& request, int64_t utime,
                              bool& publish_trajectory);

  bool has_joint_state() const { return has_joint_state_; }
  bool has_octomap() const { return pending_map_ || planner_.obstacles() != nullptr; }
  // Occupied voxels of the latest map, in the workspace.
  size_t octomap_voxels() const;
  // Maps received (and read) and maps whose grids were built for a plan.
  size_t octomaps_received() const { return octomaps_received_; }
  size_t octomaps_built() const { return octomaps_built_; }
  // Plans whose spline never verified, timed stopping at every waypoint instead.
  size_t stop_and_go_count() const { return planner_.stop_and_go_count(); }

 private:
  // The arm's joints in the latest joint state, or false if any is missing.
  bool latest_arm(ArmSide side, JointVector& q) const;
  RobotState latest_state() const;
  joint_trajectory_t to_message(ArmSide side, const Trajectory& trajectory, int64_t id,
                                int64_t utime) const;
  // What every goal type shares: the arm, the start, the options; false and
  // the refusal in `response` if the request is malformed.
  bool read_request(const plan_request_t& request, ArmSide& side, JointVector& start,
                    RobotState& state, PlanOptions& options, plan_response_t& response) const;
  // Plans one goal type into out; false and the refusal in `response` if the
  // goal itself is malformed or unreachable before any planning.
  bool plan_goal(const plan_request_t& request, ArmSide side, const JointVector& start,
                 const RobotState& state, const PlanOptions& options, PlanOutput& out,
                 PlanResult& result, plan_response_t& response);

  // Builds the grids of the map received since the last plan, if any.
  void build_pending_map();

  // The latest map's voxel centres (m) in the workspace, not yet built.
  struct PendingMap {
    std::vector<Eigen::Vector3d> centres;
    double resolution_m = 0.0;
  };

  RobotDescription robot_;
  MotionServiceParams params_;
  ArmKinematics left_, right_;
  RobotBody body_;
  AnalyticIk left_ik_, right_ik_;
  MotionPlanner planner_;
  bool has_joint_state_ = false;
  std::vector<double> positions_;  // rad, indexed like robot_.joints
  std::vector<bool> known_;        // a position has been received for the joint
  std::unique_ptr<PendingMap> pending_map_;
  size_t octomaps_received_ = 0, octomaps_built_ = 0;
};

}  // namespace ardop::motion
