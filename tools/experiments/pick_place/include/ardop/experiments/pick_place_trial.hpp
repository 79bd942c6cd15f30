// The trials of the pick-and-place experiment (paper section 3.2) around the
// placement planner (pick_place.hpp): placements from the command line or
// drawn at random within the arms' reach, where the head looks, how a trial
// is scored, and the report lines. Pure, no I/O.
//
// Scoring (our definition; the paper gives only the maxima e_x < 0.1,
// e_y < 0.7, e_z < 1 cm "of the manipulation system"): the error of a trial
// is the true position of the ball when the right gripper lets go of it minus
// the intended release point, one ball radius plus the drop clearance above
// the centre of the TRUE cup rim. It measures the whole chain: vision's
// estimate of ball and cup, the grasp, the handover, kinematics, controller
// and servos. The trial succeeds when the ball ends inside the cup (its centre
// within the cup's radius of the axis and between base and rim) and every arm
// motion completed.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <random>
#include <string>

#include "ardop/experiments/pick_place.hpp"
#include "ardop/scene/scene.hpp"

namespace ardop::experiments::pick_place {

// "x,y" or "x,y,z" (m, base frame); empty and *why set on anything else.
std::optional<Eigen::Vector3d> parse_point(const std::string& text, std::string* why);

// Where the objects stand for one trial (base frame, m).
struct Placement {
  Eigen::Vector3d ball_m;      // ball centre
  Eigen::Vector3d cup_base_m;  // centre of the cup's bottom face
};

// The table and the objects of the scene (from the scene file).
struct TrialGeometry {
  double table_top_z_m;
  double ball_radius_m;
  double cup_radius_m;
  double cup_height_m;
  Eigen::Vector2d ball_home;            // m, the scene's ball on the table
  Eigen::Vector2d cup_home;             // m, the scene's cup on the table
  Eigen::AlignedBox2d table_top;        // m, x y extent of the table's top face
  Eigen::AlignedBox2d stand_footprint;  // m, x y of the handover stand's column
};

// The trial geometry of a scene with a table, a ball and a cup.
TrialGeometry geometry_of(const scene::Scene& scene);

// A placement from --ball x,y[,z] and --cup x,y[,z]: without z the ball rests
// on the table (centre one radius above the top) and the cup stands on it.
Placement placement_from(const TrialGeometry& g, const Eigen::Vector3d& ball, bool ball_has_z,
                         const Eigen::Vector3d& cup_base, bool cup_has_z);

// The planner's view of a placement: ball centre and cup rim centre.
Scene planner_scene(const TrialGeometry& g, const Eigen::Vector3d& ball_m,
                    const Eigen::Vector3d& cup_base_m);

// Draws placements until the planner plans one (at most max_draws; empty
// then), deterministic per seed: the ball uniformly on the left arm's half of
// the table (y > 0), the cup on the right arm's (y < 0), each wholly on the
// top and kFootprintGap_m clear of the stand and of each other. The planner
// keeps those both arms reach, so the trials cover every reachable placement,
// not a square around the scene's; reach with a margin: also with either
// object kReachMargin_m away in x or y, since the experiment plans from where
// vision sees the objects (a placement reached from its true position by a
// millimetre was refused from vision's).
class RandomPlacements {
 public:
  static constexpr double kFootprintGap_m = 0.01;
  static constexpr double kReachMargin_m = 0.01;
  RandomPlacements(const TrialGeometry& geometry, uint32_t seed);
  std::optional<Placement> next(const PickPlacePlanner& planner, int max_draws = 5000);

 private:
  TrialGeometry geometry_;
  std::mt19937 rng_;
};

// The intended release point over a cup standing at cup_base.
Eigen::Vector3d release_point(const TrialGeometry& g, const Eigen::Vector3d& cup_base_m,
                              const PlanParams& params);
// The ball rests in the cup: its centre within the cup's radius of the axis,
// above the base and below the rim (only inside the cup can it be there).
bool ball_in_cup(const TrialGeometry& g, const Eigen::Vector3d& ball_m,
                 const Eigen::Vector3d& cup_base_m);

struct TrialResult {
  bool success = false;
  bool scored = false;                                // the ball was released: errors exist
  Eigen::Vector3d error_m = Eigen::Vector3d::Zero();  // m, true release minus intended
  std::string failure;                                // why not, "" on success
};

// Per-trial and maximum errors, and the report's last line.
class TrialSummary {
 public:
  void add(const TrialResult& result);
  int trials() const { return trials_; }
  int succeeded() const { return succeeded_; }
  Eigen::Vector3d max_abs_error_m() const { return max_error_m_; }  // over scored trials
  // "pick-place: K/N succeeded, max error e_x=A e_y=B e_z=C cm"
  std::string last_line() const;

 private:
  int trials_ = 0;
  int succeeded_ = 0;
  Eigen::Vector3d max_error_m_ = Eigen::Vector3d::Zero();
};
// "trial 3: ok, e_x=0.12 e_y=-0.05 e_z=0.30 cm" or "trial 3: FAILED (why)".
std::string trial_line(int index, const TrialResult& result);

// The experiment's procedure values that ardop-pick-place and its tests share.
// m between the gripper capsule and the ball at a pre-pose: ardop-motion's 5 mm
// margin, a voxel of the 1 cm map (its cube reaches up to a voxel above the
// true top) and 1 cm for depth noise and a tilted capsule's round end (at
// 1.5 cm one random placement's pre-grasp was refused: 2.8 mm from a voxel).
constexpr double kPrePoseClearance_m = 0.025;
constexpr double kSightGridStep_m = 0.04;  // m, between the table places kept in view
constexpr double kReadyHeight_m = 0.15;    // m, the ready pose's grasp point above the table

// The planner parameters of the experiment's grasp and drop: the pre-poses far
// enough back along the approach that the gripper's collision capsule
// (gripper_radius around the fingertips, gripper_extension beyond the grasp
// point) clears the ball by kPrePoseClearance_m (the way there is planned
// around the ball, only the last straight stretch may touch it), and the
// release over the cup where the capsule clears the rim by as much (the ball
// falls the rest; the rim funnels it in from up to a radius off).
PlanParams experiment_plan_params(const TrialGeometry& geometry,
                                  const CollisionDescription& shapes);

// A line of sight: from the camera, the head aimed at the target, to the
// target (base frame, m).
struct SightLine {
  Eigen::Vector3d camera_m;
  Eigen::Vector3d target_m;
};

// The lines of sight to where the objects may stand: a grid (step_m) over
// the table top at the given height, the points within an arm's reach of its
// shoulder on that arm's half.
std::vector<SightLine> table_sight_lines(const RobotDescription& robot,
                                         const PickPlacePlanner& planner,
                                         const TrialGeometry& geometry, double height_m,
                                         double step_m);

// How many of the lines the arm at q hides: a collision capsule of the arm
// comes within clearance_m of the line (e.g. an object's radius: the whole
// top stays in view).
int hidden_lines(const RobotDescription& robot, ArmSide arm, const motion::JointVector& q,
                 const std::vector<SightLine>& lines, double clearance_m);

// The arm's ready pose: the gripper pointing down, ready_height_m above the
// table's top, on the arm's side, near the table's near edge, where it hides
// none of `keep_in_view` (clearance_m, as hidden_lines) from the camera: the
// head looks at the objects with both arms there. Hanging at rest (q = 0)
// the hand is below the table top and behind its edge; every trial's way to
// the objects starts and ends here, so the planner only has to find the way
// from rest up past the edge once per trial, with the rest over the table.
// Searched over the edge and out over the table first, then behind the edge
// and further out to the side; of the poses the arm reaches, the first that
// hides nothing, else the one hiding fewest lines (*hidden says how many).
// Empty and *why if nothing there is reached.
std::optional<ArmPose> ready_pose(const PickPlacePlanner& planner, ArmSide arm,
                                  double table_near_edge_x_m, double table_top_z_m,
                                  double ready_height_m, const std::vector<SightLine>& keep_in_view,
                                  double clearance_m, int* hidden, std::string* why);

// Pan and tilt (rad, within the head's limits) that point the camera's
// optical axis closest to `target_m` (base frame); searched on a grid refined
// twice, to ~0.1 degree.
struct HeadAim {
  double pan_rad;
  double tilt_rad;
  double off_axis_rad;  // rad, angle between the optical axis and the target
};
HeadAim aim_head(const RobotDescription& robot, const Eigen::Vector3d& target_m);

}  // namespace ardop::experiments::pick_place
