// The Tic-Tac-Toe board read on the simulator's camera: the scene of
// config/scenes/tictactoe.yaml built by ardop-sim's own world and Kinect
// renderer (ardop_sim_physics, ardop_sim_render, noise model on), the head
// aimed at the board and still, O and X tokens dropped by physics into random
// cells (states drawn by a seeded generator, not chosen by hand, each token
// off the cell's centre and turned as a human would lay it), and ardop-vision's
// detector reading the 3 x 3 state in the scene's cell convention. Lock-step by
// construction: the test steps the world and renders when it chooses.
#include <gtest/gtest.h>

#include <cstdio>
#include <optional>
#include <random>

#include "ardop/experiments/tictactoe_play.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/sim/renderer.hpp"
#include "ardop/sim/scene_objects.hpp"
#include "ardop/sim/world.hpp"
#include "ardop/vision/detectors.hpp"
#include "ardop/vision/vision_config.hpp"

namespace {

using namespace ardop;
namespace ttt = ardop::experiments::tictactoe;

const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}
const scene::Scene& ttt_scene() {
  static const scene::Scene s = scene::load_scene(ARDOP_SOURCE_DIR "/config/scenes/tictactoe.yaml");
  return s;
}
const vision::VisionConfig& vision_config() {
  static const vision::VisionConfig c =
      vision::load_vision_config(ARDOP_SOURCE_DIR "/config/vision.yaml");
  return c;
}

void run(sim::World& world, double seconds) {
  const int64_t n = std::llround(seconds / world.step_s());
  for (int64_t i = 0; i < n; ++i) world.step();
}

// The world of the scene, every servo powered at zero, the head aimed at the board.
struct SimulatedView {
  sim::World world{robot()};
  sim::Renderer renderer;
  vision::Intrinsics intrinsics = vision::Intrinsics::from(robot().camera);
  vision::Detector detector{vision_config().detection, vision_config().depth_noise, intrinsics};

  // aim: where the head looks (the board's centre unless given).
  explicit SimulatedView(uint64_t seed, std::optional<Eigen::Vector3d> aim_at = std::nullopt)
      : renderer(robot().camera, seed) {
    for (const sim::ObjectSpec& spec : sim::scene_objects(ttt_scene()))
      EXPECT_EQ(world.add_object(spec), sim::ObjectResult::kOk) << spec.name;
    for (size_t id = 0; id < robot().joints.size(); ++id) world.set_target_rad(int(id), 0.0);
    const ttt::HeadAim aim = ttt::aim_head_at(motion::HeadKinematics(robot()),
                                              aim_at.value_or(ttt_scene().board->to_base({0, 0})));
    world.set_target_rad(robot().head_joint_ids[0], aim.pan_rad);
    world.set_target_rad(robot().head_joint_ids[1], aim.tilt_rad);
    run(world, 2.0);
  }

  vision::DetectionResult look() {
    std::vector<sim::RenderPrimitive> primitives;
    world.render_primitives(&primitives);
    sim::Frame frame;
    renderer.render(primitives, world.base_from_camera_optical(), &frame);
    // Vision locates with the head angles it is told (the joint states), not the truth.
    const motion::HeadKinematics head(robot());
    const Eigen::Isometry3d cam =
        head.base_from_camera_optical(world.joint_position(robot().head_joint_ids[0]),
                                      world.joint_position(robot().head_joint_ids[1]));
    const cv::Mat rgb(frame.height, frame.width, CV_8UC3, frame.rgb.data());
    const vision::DepthView depth{frame.width, frame.height, 2 * static_cast<size_t>(frame.width),
                                  vision::DepthView::Format::kU16Millimetres,
                                  reinterpret_cast<const uint8_t*>(frame.depth_mm.data())};
    vision::DetectionResult result;
    detector.detect(rgb, depth, cam, &result);
    return result;
  }
};

Eigen::Isometry3d flat_at(const Eigen::Vector3d& p, double yaw) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = p;
  return pose;
}

}  // namespace

TEST(TicTacToeBoardRead, TheAimedHeadSeesTheWholeEmptyBoard) {
  SimulatedView view(1);
  const vision::DetectionResult r = view.look();
  ASSERT_TRUE(r.board.found);
  EXPECT_TRUE(r.board.complete);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(r.board.cells[i], 0) << "cell " << i;
  const scene::Board& board = *ttt_scene().board;
  const Eigen::Vector3d centre =
      0.25 * (r.board.corners[0] + r.board.corners[1] + r.board.corners[2] + r.board.corners[3]);
  EXPECT_LT((centre.head<2>() - board.center).norm(), 0.01);
}

// A token in cell (row, col) of the scene is read in that cell: the one convention.
TEST(TicTacToeBoardRead, CellsFollowTheScenesConvention) {
  SimulatedView view(2);
  const scene::Scene& s = ttt_scene();
  const Eigen::Vector3d up(0, 0, 0.5 * s.tokens.thickness + 0.001);
  // Row 0 nearest the robot (smallest x), col 0 on its right (smallest y).
  ASSERT_LT(s.board->cell_center(0, 1).x(), s.board->cell_center(2, 1).x());
  ASSERT_LT(s.board->cell_center(1, 0).y(), s.board->cell_center(1, 2).y());
  view.world.add_object(
      sim::token_object(s, scene::TokenType::kO, "o", flat_at(s.board->cell_center(0, 2) + up, 0)));
  view.world.add_object(
      sim::token_object(s, scene::TokenType::kX, "x", flat_at(s.board->cell_center(2, 0) + up, 0)));
  run(view.world, 0.3);
  const vision::DetectionResult r = view.look();
  ASSERT_TRUE(r.board.complete);
  for (int i = 0; i < 9; ++i) {
    const int expected = i == ttt::cell_of(0, 2) ? 2 : i == ttt::cell_of(2, 0) ? 1 : 0;
    EXPECT_EQ(r.board.cells[i], expected) << "cell " << i;
  }
}

// Random positions of a game (legal counts, O first), tokens laid off-centre
// and turned, noise on: every cell read right. Prints board_read_rate.
TEST(TicTacToeBoardRead, RandomBoardStatesAreReadWithNoiseOn) {
  const scene::Scene& s = ttt_scene();
  const scene::Board& board = *s.board;
  std::mt19937_64 rng(20261216);
  std::uniform_real_distribution<double> offset(-0.012, 0.012), turn(-M_PI, M_PI);
  constexpr int kStates = 12;
  int read_right = 0;
  for (int state = 0; state < kStates; ++state) {
    SimulatedView view(100 + state);
    // A position reached by play: k plies of alternating O and X into random cells.
    std::vector<int> cells = {0, 1, 2, 3, 4, 5, 6, 7, 8};
    std::shuffle(cells.begin(), cells.end(), rng);
    const int plies = 1 + static_cast<int>(rng() % 9);
    std::array<int, 9> expected{};
    for (int k = 0; k < plies; ++k) {
      const int cell = cells[k];
      const bool o = k % 2 == 0;
      expected[cell] = o ? 2 : 1;
      const Eigen::Vector3d at =
          board.cell_center(ttt::row_of(cell), ttt::col_of(cell)) +
          Eigen::Vector3d(offset(rng), offset(rng), 0.5 * s.tokens.thickness + 0.002);
      ASSERT_EQ(view.world.add_object(
                    sim::token_object(s, o ? scene::TokenType::kO : scene::TokenType::kX,
                                      "token_" + std::to_string(k), flat_at(at, turn(rng)))),
                sim::ObjectResult::kOk);
    }
    run(view.world, 0.3);  // the tokens drop the last 2 mm and settle
    const vision::DetectionResult r = view.look();
    bool right = r.board.complete;
    for (int i = 0; i < 9; ++i) {
      EXPECT_EQ(r.board.cells[i], expected[i]) << "state " << state << " cell " << i;
      right = right && r.board.cells[i] == expected[i];
    }
    read_right += right;
  }
  std::printf("board_read_rate %.3f over %d random states (noise on)\n",
              static_cast<double>(read_right) / kStates, kStates);
  EXPECT_EQ(read_right, kStates);
}

// The sim's grasp constraint takes the 3 cm x 3 mm card X from the human's
// hand (a held object), near the fingertips as ardop-tictactoe holds it,
// carries it as the arm moves, and lets it fall flat when the gripper opens.
TEST(TicTacToeBoardRead, TheGripperTakesTheCardXFromTheHumansHandAndLetsItFall) {
  const scene::Scene& s = ttt_scene();
  sim::World world(robot());
  for (const sim::ObjectSpec& spec : sim::scene_objects(s)) world.add_object(spec);
  for (size_t id = 0; id < robot().joints.size(); ++id) world.set_target_rad(int(id), 0.0);
  const ArmDescription& arm = robot().arm(ArmSide::kLeft);
  const double open =
      0.065 / robot().gripper.open_gap * robot().joints[arm.gripper_id].limits.max_position;
  world.set_target_rad(arm.gripper_id, open);
  // Forearm forward and the wrist bent so the gripper points down over the table.
  world.set_target_rad(arm.joint_ids[1], -1.2);
  world.set_target_rad(arm.joint_ids[2], 1.2);
  run(world, 3.0);
  const Eigen::Isometry3d hand = world.arm_frame(ArmSide::kLeft, 6);
  const Eigen::Vector3d z6 = hand.linear().col(2);
  const Eigen::Vector3d token_at =
      hand.translation() + (robot().collision.gripper_extension - 0.005) * z6;
  sim::ObjectSpec x = sim::token_object(s, scene::TokenType::kX, "x", flat_at(token_at, 0));
  x.pose.linear() = hand.linear();  // flat across the fingers
  x.held = true;
  ASSERT_EQ(world.add_object(x), sim::ObjectResult::kOk);
  run(world, 0.5);
  EXPECT_LT((world.object_pose("x").translation() - token_at).norm(), 1e-6);  // held still
  world.set_target_rad(arm.gripper_id, 0.0);
  run(world, 1.0);
  EXPECT_EQ(world.grasped_object(ArmSide::kLeft), "x");
  EXPECT_NEAR(world.finger_gap(ArmSide::kLeft), s.tokens.x_side, 0.003);
  // The arm moves: the token goes with it.
  world.set_target_rad(arm.joint_ids[0], 0.3);
  run(world, 2.0);
  const Eigen::Isometry3d moved = world.arm_frame(ArmSide::kLeft, 6);
  EXPECT_LT((world.object_pose("x").translation() - (moved * (hand.inverse() * token_at))).norm(),
            0.003);
  // Open: it falls onto the table.
  world.set_target_rad(arm.gripper_id, open);
  run(world, 2.0);
  EXPECT_EQ(world.grasped_object(ArmSide::kLeft), "");
  EXPECT_LT(world.object_pose("x").translation().z(), s.table->top_z + 0.01);
}

// The serving arm waiting at its rest hides no cell: a full board is read whole.
TEST(TicTacToeBoardRead, TheArmAtRestHidesNoCell) {
  SimulatedView view(9);
  const scene::Scene& s = ttt_scene();
  const ArmDescription& arm = robot().arm(ArmSide::kLeft);
  const motion::JointVector rest = ttt::rest_pose(ArmSide::kLeft);
  for (int k = 0; k < kArmJointCount; ++k) view.world.set_target_rad(arm.joint_ids[k], rest[k]);
  std::array<int, 9> expected{};
  for (int cell = 0; cell < 9; ++cell) {
    const bool o = cell % 2 == 0;
    expected[cell] = o ? 2 : 1;
    const Eigen::Vector3d at = s.board->cell_center(ttt::row_of(cell), ttt::col_of(cell)) +
                               Eigen::Vector3d(0, 0, 0.5 * s.tokens.thickness + 0.001);
    view.world.add_object(sim::token_object(s, o ? scene::TokenType::kO : scene::TokenType::kX,
                                            "t" + std::to_string(cell), flat_at(at, 0.2 * cell)));
  }
  run(view.world, 3.0);
  // The arm really is at rest (the servos got there), beside the body above the table.
  const motion::ArmKinematics kinematics(robot(), ArmSide::kLeft);
  EXPECT_LT((view.world.arm_frame(ArmSide::kLeft, 6).translation() -
             kinematics.forward(rest).translation())
                .norm(),
            0.01);
  EXPECT_GT(view.world.arm_frame(ArmSide::kLeft, 6).translation().z(), s.table->top_z + 0.05);
  const vision::DetectionResult r = view.look();
  ASSERT_TRUE(r.board.complete);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(r.board.cells[i], expected[i]) << "cell " << i;
}

// Two O discs in neighbouring rows, each laid as far towards the other as the
// simulated human lays them (1 cm: they touch across the row line) or a few
// millimetres farther (they overlap): one colour blob in the image. Both are
// read, each in its own cell, from the head's view of a game (game_view), in
// every column and for both pairs of rows. (Read as one O between them, the
// new O in the far row went unseen: 2 errors in 40 games of --seed 12.)
TEST(TicTacToeBoardRead, OsTouchingAcrossARowLineAreBothRead) {
  const scene::Scene& s = ttt_scene();
  const Eigen::Vector3d up(0, 0, 0.5 * s.tokens.thickness + 0.001);
  const Eigen::Vector3d aim = ttt::game_view(s, ttt::kSupplyNearBoard_m).target_m;
  int seed = 300;
  for (double toward : {0.010, 0.012}) {
    for (int near_row = 0; near_row < 2; ++near_row) {
      for (int col = 0; col < 3; ++col) {
        SimulatedView view(seed++, aim);
        const Eigen::Vector3d shift(toward, 0,
                                    0);  // board x is along the rows, away from the robot
        view.world.add_object(sim::token_object(
            s, scene::TokenType::kO, "near",
            flat_at(s.board->cell_center(near_row, col) + up + shift, 0.3 * col)));
        view.world.add_object(sim::token_object(
            s, scene::TokenType::kO, "far",
            flat_at(s.board->cell_center(near_row + 1, col) + up - shift, -0.2 * col)));
        run(view.world, 0.3);
        const vision::DetectionResult r = view.look();
        ASSERT_TRUE(r.board.complete);
        const int a = ttt::cell_of(near_row, col), b = ttt::cell_of(near_row + 1, col);
        for (int i = 0; i < 9; ++i) {
          EXPECT_EQ(r.board.cells[i], i == a || i == b ? 2 : 0)
              << "cell " << i << ", Os in cells " << a << " and " << b << " each " << toward * 100
              << " cm towards the other";
        }
      }
    }
  }
}
