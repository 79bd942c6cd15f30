// ardop-tictactoe: the paper's Tic-Tac-Toe experiment (section 3.3). The robot
// reads the board by ardop-vision after each human move (ARDOP_DETECTIONS'
// board_cells, trusted after several agreeing frames), plays X with the perfect
// strategy of ardop_tictactoe (X never loses), takes the X token where the
// human hands it over (the scene's x_supply) and places it in the chosen cell
// with the arm the scene assigns to it, through ardop-motion and
// ardop-controller.
//
// In simulation the human is --opponent random|perfect|script:CELLS acting
// through SIM_COMMAND: it lays an O token flat in a cell (a little off the
// centre and turned, as a hand would) and holds an X token up at x_supply for
// the gripper to take. The scorer reads SIM_GROUND_TRUTH only to check where
// the robot's X tokens ended up; perception never uses it.
//
// Errors (each ends its game, counted in E, and the program exits 1): a board
// read that is not the board the game must have (a misread, or an illegal
// human move), an X misplaced (by vision or by the true pose), a failed grasp,
// a plan or execution that failed. Last line:
//   tictactoe: N games, W won, D drawn, L lost, E errors
//
//   ardop-tictactoe --sim --fast --games 3 --opponent random
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/experiments/tictactoe.hpp"
#include "ardop/experiments/tictactoe_play.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/runtime/log.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments;
using namespace ardop::experiments::tictactoe;

// Motion constants (m, s) and why.
// The token's centre sits this far beyond the end-effector origin along the
// approach, 5 mm inside the fingertips (which reach gripper_extension beyond
// it): the fingers hold it near their tips, so the tips stay above the board
// when the token is let go just over it.
constexpr double kTokenInsideTips_m = 0.005;
// The token is let go with its underside this high over the board: the tips
// then clear the sheet and the 3 mm tokens next to it; a 2 g card falls flat
// from there.
constexpr double kReleaseHeight_m = 0.012;
// Pre-grasp and lift: this far back along the approach, clear of the token
// the human holds and of the tokens on the board.
constexpr double kApproachDistance_m = 0.06;
// Before the joint-space moves to and from the rest the hand rises above the
// pre-grasp and pre-place points, as high as the arm reaches with the same
// approach (the first of these it reaches): the swing between a reach over the
// table and the rest beside the body then passes high over the tokens (a
// swing from 6 cm up knocked an O off the near row).
constexpr double kTransitLifts_m[] = {0.12, 0.09, 0.06, 0.03};
constexpr double kGripGapOpen_m = 0.065;  // m: open around the 3 cm X (4.2 cm diagonal)
// m: opened just past the X to let it go: a finger opened wide over the board
// pushed the O of the neighbouring cell 1 cm (seen by the scorer).
constexpr double kGripGapRelease_m = 0.045;
constexpr double kVelocityScale = 0.8;    // of the joint velocity limits
constexpr double kGripperTolerance_rad = 0.02;
constexpr double kSettle_s = 0.3;  // s for a token to drop and settle before the board is read
constexpr double kHumanMoveTimeout_s = 15.0;  // s to see the simulated human's move on the board
constexpr double kRealHumanTurn_s = 300.0;    // s a real human (--opponent human) may think
// A real human puts the X between the open fingers at x_supply: the gripper
// waits this long there before it closes.
constexpr double kHandOverWait_s = 5.0;
constexpr double kPlanTimeout_s = 30.0;
constexpr int kTrustedReads = 3;       // frames in a row that must agree (StableBoardReader)
constexpr double kPlanBudget_s = 3.0;  // s of planning per request (the default 1 s is short
                                       // for a path around the map on a busy machine)

struct Options {
  int games = 1;
  std::string opponent = "random";
  std::string first = "human";  // human | robot | alternate
  std::string scene_path = ARDOP_SOURCE_DIR "/config/scenes/tictactoe.yaml";
  int seed = 1;
  double camera_rate_hz = 5.0;
  std::string run_dir;
  std::string record;
  std::string snapshot_dir;
  bool plan_around_map = false;
};

// Feeds ARDOP_DETECTIONS' board into a StableBoardReader while armed.
struct BoardWatch {
  bool active = false;
  int64_t after_utime = 0;  // frames taken before this do not count
  StableBoardReader reader{kTrustedReads};
  std::optional<Board> trusted;
  int64_t frames = 0, bad_codes = 0;

  void on_detections(const detections_t& d) {
    if (!active || d.utime < after_utime || trusted) return;
    ++frames;
    std::array<int8_t, kCellCount> codes{};
    for (int i = 0; i < kCellCount; ++i) codes[i] = d.board_cells[i];
    const auto board = board_from_codes(codes);
    if (!board) {
      ++bad_codes;
      return;
    }
    trusted = reader.add(*board, d.board_found && d.board_complete);
  }
};

// The robot: one arm moving tokens, the head looking at the board.
class Robot {
 public:
  // plan_around_map: the arm's moves between the supply, the board and the
  // rest are planned around vision's OctoMap (see --plan-around-map).
  // hand_over_wait_s: at x_supply, before closing (a real human puts the token in).
  Robot(Session& session, const scene::Scene& scene, BoardWatch& watch, bool plan_around_map,
        double hand_over_wait_s)
      : session_(session),
        robot_(session.node().robot()),
        scene_(scene),
        watch_(watch),
        plan_around_map_(plan_around_map),
        hand_over_wait_s_(hand_over_wait_s) {}

  // The board as vision reads it now: a trusted read of frames after `after_utime`.
  std::optional<Board> read_board(int64_t after_utime, double timeout_s, std::string* why) {
    watch_.trusted.reset();
    watch_.reader.reset();
    watch_.after_utime = after_utime;
    watch_.active = true;
    const bool ok = session_.wait_until([&] { return watch_.trusted.has_value(); }, timeout_s, why);
    watch_.active = false;
    if (!ok) {
      *why = "no trusted board read (" + std::to_string(watch_.frames) +
             " frames seen; is the whole board in view?): " + *why;
      return std::nullopt;
    }
    return watch_.trusted;
  }

  bool look_at_board(std::string* why) {
    const HeadAim aim = aim_head_at(motion::HeadKinematics(robot_), scene_.board->to_base({0, 0}));
    if (!session_.point_head(aim.pan_rad, aim.tilt_rad, 20.0, why)) {
      *why = "pointing the head at the board: " + *why;
      return false;
    }
    return session_.pause(0.5, why);
  }

  // Takes the X token at x_supply and lays it in `cell`; the arm ends at rest.
  bool place_x(int cell, std::string* why) {
    const scene::Board& board = *scene_.board;
    const ArmSide side = scene::Arm::kLeft == board.serving_arm[row_of(cell)][col_of(cell)]
                             ? ArmSide::kLeft
                             : ArmSide::kRight;
    const scene::TokenSupply& supply = *scene_.x_supply;
    if ((supply.arm == scene::Arm::kLeft) != (side == ArmSide::kLeft)) {
      *why = std::string("cell ") + std::to_string(cell) + " is served by the " +
             (side == ArmSide::kLeft ? "left" : "right") +
             " arm, x_supply by the other: " + "a handover between the arms is not implemented";
      return false;
    }
    side_ = side;
    const Eigen::Vector3d down = supply.approach.normalized();
    const double grip = robot_.collision.gripper_extension - kTokenInsideTips_m;
    // Frame 6 origin for a token centre `c` held with the approach `a`.
    auto hold = [&](const Eigen::Vector3d& c, const Eigen::Vector3d& a) { return c - grip * a; };
    const Eigen::Vector3d grasp = hold(supply.position, down);
    const Eigen::Vector3d above_supply = grasp - kApproachDistance_m * down;
    const Eigen::Vector3d place_down = -Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d token_at =
        board.cell_center(row_of(cell), col_of(cell)) +
        Eigen::Vector3d(0, 0, 0.5 * scene_.tokens.thickness + kReleaseHeight_m);
    const Eigen::Vector3d release = hold(token_at, place_down);
    const Eigen::Vector3d above_cell = release - kApproachDistance_m * place_down;

    return gripper(kGripGapOpen_m, why) &&
           reach_from_above(above_supply, down, "over x_supply", why) &&
           line_to(grasp, "down to the X token", why) &&
           (hand_over_wait_s_ <= 0 || session_.pause(hand_over_wait_s_, why)) &&
           gripper(0.0, why) && session_.pause(0.3, why) &&
           line_to(above_supply, "lifting the X token", why) &&
           reach(above_cell, place_down, "over cell " + std::to_string(cell), why,
                 supply.position) &&
           line_to(release, "down to cell " + std::to_string(cell), why) &&
           gripper(kGripGapRelease_m, why) && session_.pause(0.3, why) &&
           line_to(above_cell, "up from the board", why) &&
           rise(above_cell, "high over the board", why) && rest(true, why);
  }

  // To the arm's rest between moves (rest_pose). avoid: around vision's map
  // (from over the board); without, the joint path (from the hanging start,
  // whose hand is under the table top: the planner's map has only the top
  // surface, and the straight joint path up to the rest is clear of it).
  bool rest(bool avoid, std::string* why) {
    plan_request_t request{};
    request.goal_type = plan_request_t::GOAL_JOINTS;
    const motion::JointVector q = rest_pose(side_);
    for (int k = 0; k < kArmJointCount; ++k) request.joint_goal[k] = q[k];
    request.orientation[0] = 1;
    request.avoid_obstacles = avoid && plan_around_map_;
    return move(request, "to rest", why);
  }

  // Opens the gripper and rests, after an error (best effort).
  void recover() {
    std::string ignored;
    gripper(kGripGapOpen_m, &ignored);
    rest(true, &ignored) || rest(false, &ignored);
  }

 private:
  std::vector<std::string> arm_joint_names() const {
    std::vector<std::string> names;
    for (int id : robot_.arm(side_).joint_ids) names.push_back(robot_.joints[id].name);
    return names;
  }

  bool gripper(double gap_m, std::string* why) {
    const JointDescription& joint = robot_.joints[robot_.arm(side_).gripper_id];
    const double angle =
        std::clamp(gap_m / robot_.gripper.open_gap, 0.0, 1.0) * joint.limits.max_position;
    if (!session_.move_joints({joint.name}, {angle}, kGripperTolerance_rad, 10.0, why)) {
      *why = (gap_m > 0 ? "opening " : "closing ") + joint.name + ": " + *why;
      return false;
    }
    return true;
  }

  bool move(plan_request_t request, const std::string& what, std::string* why) {
    return move_first({request}, what, why, nullptr);
  }

  // Plans the candidates in order and executes the first that ardop-motion
  // plans; *chosen is its index. The planner's reason for the last if none does.
  bool move_first(std::vector<plan_request_t> candidates, const std::string& what, std::string* why,
                  size_t* chosen) {
    std::optional<plan_response_t> answer;
    for (size_t i = 0; i < candidates.size(); ++i) {
      plan_request_t& request = candidates[i];
      request.arm = side_ == ArmSide::kLeft ? plan_request_t::ARM_LEFT : plan_request_t::ARM_RIGHT;
      request.velocity_scale = kVelocityScale;
      request.time_budget_s = kPlanBudget_s;
      answer = session_.plan(request, kPlanTimeout_s, why);
      if (!answer) {
        *why = what + ": no plan: " + *why;
        return false;
      }
      if (answer->error_code == plan_response_t::OK) {
        if (chosen) *chosen = i;
        break;
      }
    }
    if (!answer || answer->error_code != plan_response_t::OK) {
      *why = what + ": ardop-motion: " + (answer ? answer->error_message : "nothing to plan");
      return false;
    }
    const Execution run = session_.execute(answer->trajectory, answer->duration_s + 20.0);
    if (!run.ok()) {
      *why = what + ": " + to_string(run.state) + (run.why.empty() ? "" : ": " + run.why);
      return false;
    }
    return true;
  }

  // To a position with the gripper's z along `approach`: a joint-space path
  // planned around the obstacles of vision's map (the table, the human's hand
  // with the token, the tokens on the board). `allowed`: a box the gripper may
  // touch (where the token it holds was seen: those voxels are the token itself).
  plan_request_t reach_request(const Eigen::Vector3d& position, const Eigen::Vector3d& approach,
                               const std::optional<Eigen::Vector3d>& allowed) const {
    plan_request_t request{};
    request.goal_type = plan_request_t::GOAL_POSITION_APPROACH;
    for (int k = 0; k < 3; ++k) {
      request.position[k] = position[k];
      request.approach[k] = approach[k];
    }
    request.orientation[0] = 1;
    request.avoid_obstacles = plan_around_map_;
    if (allowed) allow_gripper_at(*allowed, "the X token in the gripper", &request);
    return request;
  }
  bool reach(const Eigen::Vector3d& position, const Eigen::Vector3d& approach,
             const std::string& what, std::string* why,
             const std::optional<Eigen::Vector3d>& allowed = std::nullopt) {
    return move(reach_request(position, approach, allowed), what, why);
  }

  // Over `point` as high as the planner finds a way (kTransitLifts_m), then
  // straight down to it.
  bool reach_from_above(const Eigen::Vector3d& point, const Eigen::Vector3d& approach,
                        const std::string& what, std::string* why) {
    std::vector<plan_request_t> candidates;
    for (double lift : kTransitLifts_m)
      candidates.push_back(reach_request(point + Eigen::Vector3d(0, 0, lift), approach, {}));
    candidates.push_back(reach_request(point, approach, {}));
    size_t chosen = 0;
    if (!move_first(candidates, what, why, &chosen)) return false;
    return chosen == candidates.size() - 1 || line_to(point, what + " (down)", why);
  }

  // Straight up from `from` (where the hand is), as high as the planner finds
  // a line (kTransitLifts_m); staying there if none.
  bool rise(const Eigen::Vector3d& from, const std::string& what, std::string* why) {
    std::vector<plan_request_t> candidates;
    for (double lift : kTransitLifts_m) {
      const auto request = line_request(from + Eigen::Vector3d(0, 0, lift), what, why);
      if (!request) return false;
      candidates.push_back(*request);
    }
    std::string not_planned;
    if (move_first(candidates, what, &not_planned, nullptr)) return true;
    ARDOP_LOG_INFO("%s: no higher line planned (%s); going on from here", what.c_str(),
                   not_planned.c_str());
    return true;
  }

  // The gripper may touch the map's voxels within kAllowedHalfSize_m of `centre`.
  static void allow_gripper_at(const Eigen::Vector3d& centre, const std::string& name,
                               plan_request_t* request) {
    constexpr double kAllowedHalfSize_m = 0.03;  // the token's half diagonal and a voxel
    request->num_allowed = 1;
    request->allowed_names = {name};
    request->allowed_min.assign(1, std::vector<double>(3));
    request->allowed_max.assign(1, std::vector<double>(3));
    for (int k = 0; k < 3; ++k) {
      request->allowed_min[0][k] = centre[k] - kAllowedHalfSize_m;
      request->allowed_max[0][k] = centre[k] + kAllowedHalfSize_m;
    }
    request->allowed_links = {plan_request_t::LINK_GRIPPER};
  }

  // A straight line of the end-effector to `position`, keeping its orientation
  // (the one the controller's joint estimate gives).
  bool line_to(const Eigen::Vector3d& position, const std::string& what, std::string* why) {
    const auto request = line_request(position, what, why);
    return request && move(*request, what, why);
  }
  std::optional<plan_request_t> line_request(const Eigen::Vector3d& position,
                                             const std::string& what, std::string* why) const {
    const std::vector<double> q = session_.joint_positions(arm_joint_names());
    if (q.size() != kArmJointCount) {
      *why = what + ": no joint state of the arm";
      return std::nullopt;
    }
    motion::JointVector joints;
    for (int k = 0; k < kArmJointCount; ++k) joints[k] = q[k];
    const Eigen::Quaterniond orientation(
        motion::ArmKinematics(robot_, side_).forward(joints).linear());
    plan_request_t request{};
    request.goal_type = plan_request_t::GOAL_CARTESIAN_LINE;
    for (int k = 0; k < 3; ++k) request.position[k] = position[k];
    request.orientation[0] = orientation.w();
    request.orientation[1] = orientation.x();
    request.orientation[2] = orientation.y();
    request.orientation[3] = orientation.z();
    return request;
  }

  Session& session_;
  const RobotDescription& robot_;
  const scene::Scene& scene_;
  BoardWatch& watch_;
  bool plan_around_map_;
  double hand_over_wait_s_;
  ArmSide side_ = ArmSide::kLeft;
};

// The simulated human: tokens through SIM_COMMAND.
class SimulatedHuman {
 public:
  SimulatedHuman(Session& session, const scene::Scene& scene, uint64_t seed)
      : session_(session), scene_(scene), rng_(seed) {}

  // Lays an O flat in the cell, up to 1 cm off its centre and turned; its name.
  std::string place_o(int cell) {
    std::uniform_real_distribution<double> offset(-0.01, 0.01), turn(-M_PI, M_PI);
    const Eigen::Vector3d at =
        scene_.board->cell_center(row_of(cell), col_of(cell)) +
        Eigen::Vector3d(offset(rng_), offset(rng_), 0.5 * scene_.tokens.thickness + 0.001);
    const std::string name = "o_token_" + std::to_string(next_++);
    place(name, sim_command_t::SHAPE_CYLINDER, {scene_.tokens.o_radius, scene_.tokens.thickness, 0},
          scene_.tokens.o_mass, scene_.tokens.o_colour, at, turn(rng_), false);
    return name;
  }

  // Holds an X token up at x_supply (flat, as the scene gives it) until a gripper takes it.
  std::string present_x() {
    const std::string name = "x_token_" + std::to_string(next_++);
    place(name, sim_command_t::SHAPE_BOX,
          {scene_.tokens.x_side, scene_.tokens.x_side, scene_.tokens.thickness},
          scene_.tokens.x_mass, scene_.tokens.x_colour, scene_.x_supply->position, 0.0, true);
    return name;
  }

  // Clears the board (and the supply) of every token it placed.
  void clear() {
    for (const std::string& name : placed_) {
      sim_command_t command{};
      command.action = sim_command_t::ACTION_REMOVE;
      command.name = name;
      session_.sim_command(command);
    }
    placed_.clear();
  }

 private:
  void place(const std::string& name, int8_t shape, const Eigen::Vector3d& size, double mass,
             const scene::Rgb& colour, const Eigen::Vector3d& at, double yaw, bool held) {
    sim_command_t command{};
    command.action = sim_command_t::ACTION_PLACE;
    command.name = name;
    command.shape = shape;
    for (int k = 0; k < 3; ++k) {
      command.size[k] = size[k];
      command.color_rgb[k] = static_cast<uint8_t>(colour[k]);
      command.position[k] = at[k];
    }
    command.mass = mass;
    command.friction = 1.0;
    command.held = held;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    command.orientation[0] = q.w();
    command.orientation[1] = q.x();
    command.orientation[2] = q.y();
    command.orientation[3] = q.z();
    session_.sim_command(command);
    placed_.push_back(name);
  }

  Session& session_;
  const scene::Scene& scene_;
  std::mt19937_64 rng_;
  int next_ = 0;
  std::vector<std::string> placed_;
};

struct GameResult {
  GameLoop loop;
  std::string error;
};

// "" when every token lies in its cell by the true poses; else the first
// problem: the robot's X misplaced or never grasped, or a token disturbed.
std::string score_tokens(const sim_ground_truth_t& truth, const scene::Scene& scene,
                         const std::vector<std::pair<std::string, int>>& on_board) {
  for (size_t k = 0; k < on_board.size(); ++k) {
    const auto& [name, cell] = on_board[k];
    const bool robots_x = k + 1 == on_board.size();
    std::string problem = "token " + name + " is not in the ground truth";
    for (int i = 0; i < truth.num_objects; ++i) {
      if (truth.object_name[i] != name) continue;
      const auto& p = truth.object_position[i];
      const auto& q = truth.object_orientation[i];
      const Eigen::Vector3d position(p[0], p[1], p[2]);
      problem = check_placement(*scene.board, scene.tokens.thickness, cell, position,
                                Eigen::Quaterniond(q[0], q[1], q[2], q[3]));
      if (!problem.empty() && robots_x && (position - scene.x_supply->position).norm() < 0.01)
        problem = "failed grasp: the X token is still at x_supply";
    }
    if (!problem.empty()) {
      return (robots_x ? "misplaced X (true pose): "
                       : "the arm disturbed " + name + " (true pose): ") +
             problem;
    }
  }
  return "";
}

// One game. Returns its record; the error (if any) says what went wrong.
// opponent: the simulated human's choices (played through `human`), or null
// for a real human, whose moves are only seen.
GameResult play(Session& session, Robot& robot, SimulatedHuman& human, Opponent* opponent,
                const scene::Scene& scene, Mark first) {
  GameResult result{GameLoop(first), ""};
  GameLoop& game = result.loop;
  std::vector<std::pair<std::string, int>> on_board;  // token name, cell: for the scorer
  std::string why;
  // The board must be empty before the game starts.
  // (a real human clears it by hand).
  const auto empty =
      robot.read_board(session.now_utime(), opponent ? 10.0 : kRealHumanTurn_s, &why);
  if (!empty) {
    game.fail("before the game: " + why);
  } else if (!(*empty == Board())) {
    game.fail("the board is not empty before the game: " + empty->to_string());
  }
  if (opponent) opponent->new_game();
  while (game.phase() != GameLoop::Phase::kOver && game.phase() != GameLoop::Phase::kError) {
    if (game.phase() == GameLoop::Phase::kHumanToMove) {
      const int cell = opponent ? opponent->choose(game.board(), Mark::kO) : -1;
      if (opponent && cell < 0) {
        game.fail("the opponent cannot move: " + opponent->reason());
        break;
      }
      if (opponent) on_board.emplace_back(human.place_o(cell), cell);
      const int64_t placed = session.now_utime() + static_cast<int64_t>(kSettle_s * 1e6);
      const double timeout_s = opponent ? kHumanMoveTimeout_s : kRealHumanTurn_s;
      const int64_t give_up = session.now_utime() + static_cast<int64_t>(timeout_s * 1e6);
      while (game.phase() == GameLoop::Phase::kHumanToMove) {
        const double left_s = static_cast<double>(give_up - session.now_utime()) * 1e-6;
        const auto seen = left_s > 0 ? robot.read_board(placed, left_s, &why) : std::nullopt;
        if (!seen) {
          game.fail(
              (opponent ? "the human's O in cell " + std::to_string(cell) : std::string("no O")) +
              " was seen: " + why);
          break;
        }
        game.observe(*seen);
      }
      continue;
    }
    // The robot's move.
    const int cell = game.robot_cell();
    const std::string token = opponent ? human.present_x() : "";
    game.start_robot_move();
    if (!session.pause(0.2, &why) || !robot.place_x(cell, &why)) {
      game.fail("placing X in cell " + std::to_string(cell) + ": " + why);
      robot.recover();
      break;
    }
    // The scorer: where did the X really end up, and is every other token
    // still in its cell (SIM_GROUND_TRUTH, scoring only)?
    // A real human's tokens are not scored (no ground truth on the robot).
    if (opponent) {
      on_board.emplace_back(token, cell);
      if (!session.fresh_ground_truth(5.0, &why)) {
        game.fail("the scorer has no SIM_GROUND_TRUTH: " + why);
        break;
      }
      const std::string problem = score_tokens(*session.ground_truth(), scene, on_board);
      if (!problem.empty()) {
        game.fail(problem);
        break;
      }
    }
    const auto seen = robot.read_board(session.now_utime(), 10.0, &why);
    if (!seen) {
      game.fail("after placing X in cell " + std::to_string(cell) + ": " + why);
      break;
    }
    game.observe(*seen);
    if (game.phase() == GameLoop::Phase::kRobotPlacing) {
      game.fail("the X placed in cell " + std::to_string(cell) + " is not seen there");
    }
  }
  result.error = game.error();
  return result;
}

std::string describe(const GameLoop& game, Mark first) {
  std::string text;
  Mark mover = first;
  for (int cell : game.moves()) {
    text += std::string(text.empty() ? "" : ", ") + to_char(mover) + " " + std::to_string(cell);
    mover = opponent_of(mover);
  }
  return text.empty() ? "no moves" : text;
}

}  // namespace

int main(int argc, char** argv) {
  ExperimentArgs args;
  try {
    args = prepare_experiment(argc, argv);
  } catch (const StackError& e) {
    std::fprintf(stderr, "ardop-tictactoe: %s\n", e.what());
    return 1;
  }
  runtime::CommandLine cli("ardop-tictactoe",
                           "The paper's Tic-Tac-Toe (section 3.3): reads the board by "
                           "ardop-vision, plays X perfectly and places X tokens with the arm.");
  Options o;
  bool sim = false, fast = false;
  cli.add_flag("--sim", &sim, "start the simulated stack itself, on an isolated bus");
  cli.add_flag("--fast", &fast, "lock-step simulation (with --sim, or a lock-step stack)");
  cli.add_option("--games", &o.games, "games to play (1..1000)");
  cli.add_option("--opponent", &o.opponent,
                 "the simulated human: random, perfect or script:CELL,CELL,... (cells "
                 "row * 3 + col, row 0 nearest the robot, col 0 on its right); human: a "
                 "real one (on the robot: its moves are seen, it hands X over at x_supply)");
  cli.add_option("--first", &o.first, "who opens each game: human, robot or alternate");
  cli.add_option("--scene", &o.scene_path, "the scene (board, tokens, x_supply)");
  cli.add_option("--seed", &o.seed, "seed of the random opponent, the human's hand and the noise");
  cli.add_option("--camera-rate", &o.camera_rate_hz,
                 "Hz of the simulated Kinect with --sim (fewer frames: faster lock-step)",
                 runtime::NumberRange{1.0, 30.0});
  cli.add_option("--run-dir", &o.run_dir, "with --sim: process logs here (default /tmp/...)");
  cli.add_option("--record", &o.record, "with --sim: lcm-logger records the bus to this file");
  cli.add_option("--snapshot", &o.snapshot_dir, "with --sim: ardop-sim writes PNGs here");
  cli.add_flag("--plan-around-map", &o.plan_around_map,
               "plan the transfers around vision's OctoMap (off by default: vision's "
               "self-filter leaves voxels of the arm near the shoulder, and ardop-motion "
               "then refuses the start; the moves' waypoints keep the arm above the "
               "table and the tokens instead)");
  return runtime::run_process(cli, args.argc(), args.argv(), [&](runtime::Node& node) -> int {
    if (o.games < 1 || o.games > 1000) throw runtime::StartupError("--games must be 1..1000");
    if (o.first != "human" && o.first != "robot" && o.first != "alternate")
      throw runtime::StartupError("--first must be human, robot or alternate");
    if (sim && o.opponent == "human")
      throw runtime::StartupError("--opponent human is a real one: not with --sim");
    std::unique_ptr<Opponent> opponent;  // null: a real human (--opponent human)
    try {
      if (o.opponent != "human")
        opponent = make_opponent(o.opponent, static_cast<uint64_t>(o.seed));
    } catch (const std::invalid_argument& e) {
      throw runtime::StartupError(std::string("--opponent: ") + e.what());
    }
    scene::Scene scene;
    try {
      scene = scene::load_scene(o.scene_path);
    } catch (const scene::SceneError& e) {
      throw runtime::StartupError(e.what());
    }
    if (!scene.board || !scene.x_supply)
      throw runtime::StartupError(o.scene_path + ": the scene has no board or no x_supply");

    std::optional<SimStack> stack;
    if (sim) {
      SimStackOptions options;
      options.bin_dir = own_bin_dir();
      options.config_path = cli.config_path();
      options.run_dir =
          o.run_dir.empty() ? "/tmp/ardop-tictactoe-" + std::to_string(getpid()) : o.run_dir;
      options.fast = fast;
      options.camera = true;
      options.camera_rate_hz = o.camera_rate_hz;
      options.scene = o.scene_path;
      options.seed = o.seed;
      options.record_path = o.record;
      options.snapshot_dir = o.snapshot_dir;
      try {
        stack.emplace(options);
      } catch (const StackError& e) {
        throw runtime::StartupError(e.what());
      }
      ARDOP_LOG_INFO("simulated stack started, logs in %s", options.run_dir.c_str());
    }
    Session session(node, stack ? &*stack : nullptr);
    BoardWatch watch;
    session.on_detections([&](const detections_t& d) { watch.on_detections(d); });
    std::string why;
    const std::vector<std::string> processes =
        stack ? stack->process_names()
              : std::vector<std::string>{"ardop-controller", "ardop-motion", "ardop-vision"};
    if (!session.wait_for_processes(processes, 120.0, &why) || !session.arm(20.0, &why)) {
      if (node.stopping()) return 0;
      ARDOP_LOG_ERROR("the stack is not ready: %s", why.c_str());
      return 1;
    }
    Robot robot(session, scene, watch, o.plan_around_map, opponent ? 0.0 : kHandOverWait_s);
    if (!robot.look_at_board(&why) || !robot.rest(false, &why)) {
      if (node.stopping()) return 0;
      ARDOP_LOG_ERROR("%s", why.c_str());
      return 1;
    }
    SimulatedHuman human(session, scene, static_cast<uint64_t>(o.seed) * 7919 + 1);
    int won = 0, drawn = 0, lost = 0, errors = 0;
    const auto wall_start = std::chrono::steady_clock::now();
    const int64_t sim_start = session.now_utime();
    for (int g = 1; g <= o.games && !node.stopping(); ++g) {
      const Mark first = o.first == "robot"       ? Mark::kX
                         : o.first == "alternate" ? (g % 2 ? Mark::kO : Mark::kX)
                                                  : Mark::kO;
      const GameResult result = play(session, robot, human, opponent.get(), scene, first);
      if (node.stopping()) break;
      const GameLoop& game = result.loop;
      const char* verdict = "error";
      if (!result.error.empty()) {
        ++errors;
      } else if (game.outcome() == Outcome::kXWins) {
        ++won, verdict = "robot (X) won";
      } else if (game.outcome() == Outcome::kDraw) {
        ++drawn, verdict = "draw";
      } else {
        ++lost, verdict = "robot (X) lost";
      }
      std::printf("game %d/%d (%s, %s first): %s -> %s\n", g, o.games,
                  opponent ? opponent->name().c_str() : "human",
                  first == Mark::kO ? "human" : "robot", describe(game, first).c_str(), verdict);
      if (!result.error.empty()) std::printf("  error: %s\n", result.error.c_str());
      const std::string grid = game.board().to_grid();
      std::printf("  board (row 0 nearest the robot first, col 0 on its right first):\n");
      for (size_t start = 0; start < grid.size();) {
        const size_t end = grid.find('\n', start);
        std::printf("    %s\n", grid.substr(start, end - start).c_str());
        start = end + 1;
      }
      std::fflush(stdout);
      human.clear();
      session.pause(0.5, &why);
    }
    if (node.stopping()) return 0;
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    ARDOP_LOG_INFO("%d games in %.1f s of robot time, %.1f s wall", o.games,
                   static_cast<double>(session.now_utime() - sim_start) * 1e-6, wall_s);
    std::printf("tictactoe: %d games, %d won, %d drawn, %d lost, %d errors\n",
                won + drawn + lost + errors, won, drawn, lost, errors);
    std::fflush(stdout);
    return errors == 0 && lost == 0 ? 0 : 1;
  });
}
