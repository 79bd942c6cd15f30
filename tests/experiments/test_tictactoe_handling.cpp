// The robot's handling of the tokens in the Tic-Tac-Toe experiment as pure
// logic (tictactoe_play.hpp): the handed-over X picked out of vision's
// detections (never an X already on the board, never one too far from where
// the human holds it), the finger gaps that take and let go of a card turned
// any way, the approach directions tried (straight down first, each tilted as
// asked), how far tilted fingers dip, the box around the resting arm where
// self-filter remnants may be touched (over the board, clear of every token
// and of the supply), and the scorer on true poses (a token out of its cell,
// a failed grasp, the token a move pushed).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ardop/experiments/tictactoe_play.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments::tictactoe;

const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}
const scene::Scene& ttt_scene() {
  static const scene::Scene s = scene::load_scene(ARDOP_SOURCE_DIR "/config/scenes/tictactoe.yaml");
  return s;
}

void add_detection(detections_t* d, const std::string& name, const Eigen::Vector3d& p, int cell) {
  d->class_name.push_back(name);
  d->confidence.push_back(0.9f);
  d->bbox.push_back({0, 0, 10, 10});
  d->position.push_back({p.x(), p.y(), p.z()});
  d->covariance.push_back(std::vector<double>(9, 0.0));
  d->size.push_back({0, 0, 0});
  d->cell.push_back(static_cast<int8_t>(cell));
  d->num_detections = static_cast<int32_t>(d->class_name.size());
}

void add_object(sim_ground_truth_t* t, const std::string& name, const Eigen::Vector3d& p,
                const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  t->object_name.push_back(name);
  t->object_position.push_back({p.x(), p.y(), p.z()});
  t->object_orientation.push_back({q.w(), q.x(), q.y(), q.z()});
  t->num_objects = static_cast<int32_t>(t->object_name.size());
}

}  // namespace

TEST(TicTacToeHandling, TheHandedOverXIsTheNearestOffTheBoardWithinTheRadius) {
  const Eigen::Vector3d supply(0.31, 0.14, -0.68);
  detections_t d{};
  EXPECT_FALSE(handed_over_x(d, supply, 0.08));                           // nothing seen
  add_detection(&d, "token_x", Eigen::Vector3d(0.31, 0.16, -0.68), 3);    // on the board: played
  add_detection(&d, "token_o", Eigen::Vector3d(0.31, 0.141, -0.68), -1);  // not an X
  add_detection(&d, "token_x", Eigen::Vector3d(0.50, 0.14, -0.68), -1);   // too far
  EXPECT_FALSE(handed_over_x(d, supply, 0.08));
  add_detection(&d, "token_x", Eigen::Vector3d(0.33, 0.15, -0.67), -1);
  add_detection(&d, "token_x", Eigen::Vector3d(0.315, 0.135, -0.679), -1);
  const auto x = handed_over_x(d, supply, 0.08);
  ASSERT_TRUE(x);
  EXPECT_NEAR((*x - Eigen::Vector3d(0.315, 0.135, -0.679)).norm(), 0.0, 1e-12);
  // A malformed message (arrays shorter than num_detections) reads only what is there.
  d.num_detections = 100;
  EXPECT_TRUE(handed_over_x(d, supply, 0.08));
}

TEST(TicTacToeHandling, TheFingersOpenPastACardTurnedAnyWay) {
  const double side = 0.03, clearance = 0.005;
  const double gap = grasp_open_gap(side, clearance);
  // A square turned by any angle is at most its diagonal wide between the fingers.
  for (double turn = 0.0; turn < M_PI / 2; turn += 0.05) {
    const double width = side * (std::fabs(std::cos(turn)) + std::fabs(std::sin(turn)));
    EXPECT_GE(gap, width + 2 * clearance - 1e-12) << turn;
  }
  EXPECT_NEAR(gap, std::sqrt(2.0) * side + 2 * clearance, 1e-12);
  // The simulated gripper opens that far.
  EXPECT_LT(gap, robot().gripper.open_gap);
}

TEST(TicTacToeHandling, ApproachesStartStraightDownAndTiltAsAsked) {
  const Eigen::Vector3d down(0, 0, -1);
  const auto approaches = approach_candidates(down, {0.25, 0.5}, 8);
  ASSERT_EQ(approaches.size(), 17u);
  EXPECT_NEAR((approaches[0] - down).norm(), 0.0, 1e-12);
  for (size_t i = 1; i < approaches.size(); ++i) {
    EXPECT_NEAR(approaches[i].norm(), 1.0, 1e-12);
    const double tilt = std::acos(approaches[i].dot(down));
    EXPECT_NEAR(tilt, i <= 8 ? 0.25 : 0.5, 1e-9) << i;
  }
  // The azimuths of one tilt are spread all around: their mean points straight down.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 1; i <= 8; ++i) sum += approaches[i];
  EXPECT_NEAR((sum / 8).normalized().dot(down), 1.0, 1e-12);
  // Zero or negative tilts add nothing.
  EXPECT_EQ(approach_candidates(down, {0.0, -1.0}, 8).size(), 1u);
}

// Every approach from the first height before any from the next (the X held up
// with a noise voxel over it is taken from 8 cm only when 6 cm plans nothing).
TEST(TicTacToeHandling, DescentsTryEveryApproachFromALowerHeightFirst) {
  const Eigen::Vector3d down(0, 0, -1);
  const auto approaches = approach_candidates(down, {0.15, 0.25}, 12);
  const auto descents = descent_candidates(down, {0.06, 0.08}, {0.15, 0.25}, 12);
  ASSERT_EQ(descents.size(), 2 * approaches.size());
  for (size_t i = 0; i < descents.size(); ++i) {
    const bool first = i < approaches.size();
    EXPECT_EQ(descents[i].height_m, first ? 0.06 : 0.08) << i;
    EXPECT_NEAR((descents[i].approach - approaches[i % approaches.size()]).norm(), 0.0, 1e-12) << i;
  }
  // No height (or none above the point) gives nothing to try.
  EXPECT_TRUE(descent_candidates(down, {}, {0.15}, 12).empty());
  EXPECT_TRUE(descent_candidates(down, {0.0, -0.02}, {0.15}, 12).empty());
}

TEST(TicTacToeHandling, TiltedFingersDipByTheirFootprint) {
  const GripperDescription& g = robot().gripper;
  EXPECT_DOUBLE_EQ(tilted_fingers_drop(g, 0.05, 0.0), 0.0);
  const double corner = std::hypot(0.5 * g.finger_width, 0.025 + g.finger_thickness);
  EXPECT_NEAR(tilted_fingers_drop(g, 0.05, 0.5), corner * std::sin(0.5), 1e-12);
  EXPECT_NEAR(tilted_fingers_drop(g, 0.05, -0.5), corner * std::sin(0.5), 1e-12);
  EXPECT_GT(tilted_fingers_drop(g, 0.06, 0.5), tilted_fingers_drop(g, 0.05, 0.5));
}

TEST(TicTacToeHandling, TheRestBoxCoversTheRestingArmAndNothingOfTheGame) {
  const scene::Scene& scene = ttt_scene();
  const motion::ArmKinematics left(robot(), ArmSide::kLeft);
  const motion::JointVector rest = rest_pose(ArmSide::kLeft);
  const double floor_z = scene.board->top_z + 0.08;
  const Box box = arm_rest_box(left, rest, robot().collision.gripper_extension, 0.085, floor_z);
  // Every frame of the resting arm above the floor lies inside it.
  motion::ArmFrames frames;
  left.frames(rest, frames);
  for (const Eigen::Isometry3d& f : frames.base_from_frame) {
    if (f.translation().z() >= floor_z) {
      EXPECT_TRUE(box.contains(f.translation()));
    }
  }
  EXPECT_GE(box.min_m.z(), floor_z);
  // Nothing the game puts on the table is inside: the tokens in every cell
  // (lying on the sheet, 1 cm off centre), the X at the supply.
  for (int cell = 0; cell < 9; ++cell) {
    const Eigen::Vector3d c = scene.board->cell_center(row_of(cell), col_of(cell));
    for (double dx : {-0.045, 0.0, 0.045}) {
      for (double dy : {-0.045, 0.0, 0.045}) {
        EXPECT_FALSE(box.contains(c + Eigen::Vector3d(dx, dy, scene.tokens.thickness)));
      }
    }
  }
  EXPECT_FALSE(box.contains(scene.x_supply->position));
  // A floor over the whole arm leaves an empty slab at the floor, never an inverted box.
  const Box high = arm_rest_box(left, rest, 0.02, 0.085, 1.0);
  EXPECT_LE(high.min_m.z(), high.max_m.z());
}

TEST(TicTacToeHandling, TheScorerNamesAMisplacedXAFailedGraspAndADisturbedToken) {
  const scene::Scene& scene = ttt_scene();
  const scene::Board& board = *scene.board;
  const double t = scene.tokens.thickness;
  const Eigen::Vector3d supply = scene.x_supply->position;
  auto resting = [&](int cell) -> Eigen::Vector3d {
    return board.cell_center(row_of(cell), col_of(cell)) + Eigen::Vector3d(0, 0, 0.5 * t);
  };
  sim_ground_truth_t truth{};
  add_object(&truth, "o_token_0", resting(4) + Eigen::Vector3d(0.008, -0.005, 0));
  add_object(&truth, "x_token_1", resting(0));
  const std::vector<std::pair<std::string, int>> on_board{{"o_token_0", 4}, {"x_token_1", 0}};
  EXPECT_EQ(score_tokens(truth, board, t, supply, on_board), "");
  // The robot's X meant for cell 2 lies in cell 0.
  const std::string misplaced =
      score_tokens(truth, board, t, supply, {{"o_token_0", 4}, {"x_token_1", 2}});
  EXPECT_EQ(misplaced.rfind("misplaced X (true pose): ", 0), 0u) << misplaced;
  // The X never left the hand of the human.
  sim_ground_truth_t held = truth;
  held.object_position[1] = {supply.x(), supply.y(), supply.z()};
  EXPECT_NE(score_tokens(held, board, t, supply, on_board).find("failed grasp"), std::string::npos);
  // The O pushed 3 cm: the arm disturbed it.
  sim_ground_truth_t pushed = truth;
  pushed.object_position[0][1] += 0.03;
  const std::string disturbed = score_tokens(pushed, board, t, supply, on_board);
  EXPECT_EQ(disturbed.rfind("the arm disturbed o_token_0", 0), 0u) << disturbed;
  // A token the ground truth lacks is named.
  EXPECT_NE(score_tokens(truth, board, t, supply, {{"o_token_9", 4}, {"x_token_1", 0}})
                .find("o_token_9 is not in the ground truth"),
            std::string::npos);
  // Which token moved, and how far.
  const auto moved = largest_displacement(truth, pushed, {"o_token_0", "x_token_1", "gone"});
  ASSERT_TRUE(moved);
  EXPECT_EQ(moved->name, "o_token_0");
  EXPECT_NEAR(moved->distance_m, 0.03, 1e-12);
  EXPECT_FALSE(largest_displacement(truth, pushed, {"gone"}));
}
