// The robot's side of the Tic-Tac-Toe experiment (paper section 3.3) as pure
// logic: what the program ardop-tictactoe decides between reading the board by
// vision and moving the arm. No LCM, no clock, no files.
//  - Cells: index row * 3 + col in the scene's convention (services/scene,
//    Board: row 0 nearest the robot, col 0 on its right, -y), which is also
//    ardop-vision's board_cells (detections_t) and tictactoe.hpp's Board.
//  - A board read is trusted once several complete reads in a row agree
//    (StableBoardReader): a frame taken while a hand or an arm passes over the
//    board, or a token still settling, does not count as a move.
//  - GameLoop: the referee. It knows the board as it must be; each trusted read
//    is either no change yet, the human's one legal O, the robot's X where it
//    was meant to go, or an error naming what is wrong (a token added where it
//    must not be, a token gone, two moves at once, an X misplaced).
//  - aim_head_at: the pan and tilt that put a point (the board's centre) on
//    the camera's optical axis, within the head's joint limits; game_view:
//    the point the head aims at during a game.
//  - await_move: the wait for a move, with what the reads showed when it
//    is not seen in time.
//  - The X token the human hands over, found among vision's token_x
//    detections (handed_over_x), and the finger gaps that fit it.
//  - The scorer's helpers on SIM_GROUND_TRUTH (simulation only, never for
//    acting): where each token on the board is (score_tokens) and which one a
//    move of the arm pushed (largest_displacement).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ardop/detections_t.hpp"
#include "ardop/experiments/tictactoe.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/sim_ground_truth_t.hpp"

namespace ardop::experiments::tictactoe {

constexpr int kRows = 3, kCols = 3;
inline int cell_of(int row, int col) {
  return row * kCols + col;
}
inline int row_of(int cell) {
  return cell / kCols;
}
inline int col_of(int cell) {
  return cell % kCols;
}

// Vision's cell codes (detections_t::CELL_EMPTY 0, CELL_X 1, CELL_O 2) as a
// Board; nullopt if any code is out of range.
std::optional<Board> board_from_codes(const std::array<int8_t, kCellCount>& codes);

// Accepts a board once `required` complete reads in a row were the same.
class StableBoardReader {
 public:
  explicit StableBoardReader(int required = 3) : required_(required) {}
  // One read; an incomplete one (board not wholly in view) breaks the run.
  // Returns the board when this read completes a run of `required`.
  std::optional<Board> add(const Board& board, bool complete);
  void reset() { run_ = 0; }

 private:
  int required_;
  int run_ = 0;
  Board last_;
};

// The change from the board that must be there to the board seen.
enum class Change {
  kNone,     // the same board
  kPlaced,   // exactly one new token of the expected mark in an empty cell, nothing else
  kIllegal,  // anything else: reason says what
};
struct BoardChange {
  Change change = Change::kNone;
  int cell = -1;       // kPlaced: where
  std::string reason;  // kIllegal: every difference, cell by cell
};
BoardChange compare_boards(const Board& expected, const Board& seen, Mark mover);

// The referee of one game: the human plays O, the robot X with perfect_move.
class GameLoop {
 public:
  enum class Phase {
    kHumanToMove,   // waiting for one new O
    kRobotToMove,   // robot_cell() says where the X goes
    kRobotPlacing,  // the X is being placed: waiting to see it there
    kOver,          // outcome() is final
    kError,         // error() says what went wrong; the game stops
  };

  explicit GameLoop(Mark first = Mark::kO);

  Phase phase() const { return phase_; }
  const Board& board() const { return board_; }  // the board as it must be now
  Outcome outcome() const { return board_.outcome(); }
  const std::string& error() const { return error_; }
  const std::vector<int>& moves() const { return moves_; }  // cells in the order played
  // kRobotToMove, kRobotPlacing: the cell of the robot's X.
  int robot_cell() const { return robot_cell_; }

  // The robot starts placing its X (kRobotToMove -> kRobotPlacing).
  void start_robot_move();
  // A trusted board read. kHumanToMove: no change keeps waiting, one legal O is
  // the human's move; kRobotPlacing: the X in robot_cell is the robot's move,
  // no change keeps waiting. Anything else ends the game in kError.
  // Returns true when the read made a move.
  bool observe(const Board& seen);
  // The game ends in error for a reason found outside the board (a failed grasp,
  // an unreachable cell, a timeout).
  void fail(const std::string& reason);

 private:
  void after_move();

  Board board_;
  Phase phase_;
  std::string error_;
  std::vector<int> moves_;
  int robot_cell_ = -1;
};
const char* to_string(GameLoop::Phase phase);

// One board read for await_move: a trusted board within timeout_s, or
// nullopt with *why saying what happened instead.
using BoardRead = std::function<std::optional<Board>(double timeout_s, std::string* why)>;

// Waits for the move `game` waits for (kHumanToMove: the human's O;
// kRobotPlacing: the robot's X) for at most timeout_s of now_s() (s, any
// clock): trusted reads are observed by `game` until one makes the move or
// ends the game in error. A read that shows the board unchanged waits on.
// When the time runs out the game fails with `what` ("the human's O in cell
// 6") and what the reads showed: how many trusted reads had the board
// unchanged (and the board), and the last failed read's reason; never an
// empty reason. True when the move was seen.
bool await_move(GameLoop& game, const std::string& what, double timeout_s,
                const std::function<double()>& now_s, const BoardRead& read);

// Where a token must end up to count as placed in `cell` of `board`: its
// centre within kPlaceTolerance_m of the cell's centre across the board (a 3
// cm X, or a 7 cm O, then lies inside its 9 x 13 cm cell, clear of the grid
// lines, with room for the centimetre a hand or a hobby-servo arm misses by),
// resting on the sheet (centre within kRestTolerance_m of the height of a token
// lying on it) and flat (tilted at most kTiltTolerance_rad). Used by the
// simulation's scorer with the true pose (SIM_GROUND_TRUTH).
constexpr double kPlaceTolerance_m = 0.02;
constexpr double kRestTolerance_m = 0.003;
constexpr double kTiltTolerance_rad = 0.26;  // 15 degrees
// "" when the token (centre position, orientation in the base frame) lies in
// the cell; else what is wrong, with the numbers.
std::string check_placement(const scene::Board& board, double token_thickness_m, int cell,
                            const Eigen::Vector3d& position_m,
                            const Eigen::Quaterniond& orientation);

// The serving arm's rest between moves, rad: upper arm forward and up,
// forearm folded down, turned outwards, so the hand waits above the table's
// height beside the body and no part of the arm hides the board from the head
// aimed at it (tests/experiments/test_tictactoe_board_read.cpp checks it with
// the simulator's camera). The right arm's is the mirror image (q0, q3, q5
// negated, as config/ardop.yaml mirrors the arms).
motion::JointVector rest_pose(ArmSide side);

// Pan and tilt that point the optical axis at `target` (base frame, m), each
// clamped to its joint limits; error_rad is the angle left between the axis
// and the target's direction.
struct HeadAim {
  double pan_rad = 0;
  double tilt_rad = 0;
  double error_rad = 0;
};
HeadAim aim_head_at(const motion::HeadKinematics& head, const Eigen::Vector3d& target);

// Where the head looks during a game: the middle of the box spanning the
// board's corners and the scene's x_supply, so one view holds the whole board
// and the X in the human's hand; a supply farther than supply_near_m from the
// board's rectangle (across the table) is left out and the head looks at the
// board alone. The scene must have a board and an x_supply.
struct GameView {
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  // base frame
  bool with_supply = false;
};
GameView game_view(const scene::Scene& scene, double supply_near_m);
// ardop-tictactoe's supply_near_m: x_supply within 15 cm of the board is kept
// in the head's one view of the game (the default scene's is 4 cm off it).
constexpr double kSupplyNearBoard_m = 0.15;

// The X token the human holds out, in one frame of ardop-vision: the token_x
// detection that lies on no board cell (cell -1: the X tokens already played
// lie in their cells) nearest to `expected_m` (where the human holds it, the
// scene's x_supply) and within radius_m of it; its position is the centre of
// the token's visible top (detections_t). nullopt when there is none.
std::optional<Eigen::Vector3d> handed_over_x(const detections_t& detections,
                                             const Eigen::Vector3d& expected_m, double radius_m);

// m between the finger pads open around a square token of side_m turned any
// way about the vertical: its diagonal with clearance_m on each side. Also the
// gap that lets it go: the fingers hold a turned square by its corners, up to
// its diagonal apart, and let go only when opened past where they hold it.
double grasp_open_gap(double side_m, double clearance_m);

// Approach directions (unit gripper z axes) for taking or laying a token,
// most vertical first: `down` itself, then tilted from it by each angle of
// tilts_rad (in order) towards `azimuths` directions evenly around it. The
// hand always moves vertically onto the token; only the gripper tilts, and
// only as far as the arm needs (the straight-down approach is not reached
// everywhere: docs/workspace.md).
std::vector<Eigen::Vector3d> approach_candidates(const Eigen::Vector3d& down,
                                                 const std::vector<double>& tilts_rad,
                                                 int azimuths);

// The descents tried for taking or laying a token, in order: for each height
// of heights_m (m over the point where the token is taken or let go, from
// where the hand moves vertically), every approach of approach_candidates.
// A lower height is tried with every approach before a higher one (a higher
// one costs a longer slow line each way).
struct DescentCandidate {
  double height_m = 0.0;
  Eigen::Vector3d approach = Eigen::Vector3d::Zero();  // unit gripper z axis
};
std::vector<DescentCandidate> descent_candidates(const Eigen::Vector3d& down,
                                                 const std::vector<double>& heights_m,
                                                 const std::vector<double>& tilts_rad,
                                                 int azimuths);

// m, how far the lowest point of the open fingers lies below their tips'
// centre when the gripper is tilted tilt_rad from vertical: the corners of
// the fingers' footprint (finger_width across, gap_m + 2 finger_thickness
// along the opening) dip by their distance from the axis times sin(tilt).
// A tilted release is made this much higher so the fingers stay as far over
// the sheet as a vertical one.
double tilted_fingers_drop(const GripperDescription& gripper, double gap_m, double tilt_rad);

// The box around the serving arm at its rest where the arm may touch map
// voxels: ardop-vision's self-filter leaves voxels of the arm itself there
// (seen from the head, the arm that rests between moves hides them from the
// rays that would clear them), and ardop-motion then refuses the rest as a
// start, and goals whose upper arm or forearm pass near it. The bounding box
// of the arm's frame origins at `q` (shoulder to the end-effector frame) and
// of the point tip_m beyond the end-effector frame along its z (the
// fingertips), grown by grow_m each way, and cut at floor_z: the caller keeps
// the floor over everything the game puts on the table (the board, its
// tokens), so those are always avoided.
struct Box {
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();  // m, base frame
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();  // m
  bool contains(const Eigen::Vector3d& p) const {
    return (p.array() >= min_m.array()).all() && (p.array() <= max_m.array()).all();
  }
};
Box arm_rest_box(const motion::ArmKinematics& arm, const motion::JointVector& q, double tip_m,
                 double grow_m, double floor_z);

// The scorer, on the true poses: "" when every token of `on_board` (name,
// cell) lies in its cell (check_placement); else the first problem. The last
// entry is the robot's X just placed: an X still within 1 cm of `supply_m` is
// a failed grasp; any other token out of its cell was disturbed by the arm.
std::string score_tokens(const sim_ground_truth_t& truth, const scene::Board& board,
                         double token_thickness_m, const Eigen::Vector3d& supply_m,
                         const std::vector<std::pair<std::string, int>>& on_board);

// Which of `names` moved farthest between two ground truths (m); names that
// either message lacks are skipped; nullopt when none is in both.
struct Displacement {
  std::string name;
  double distance_m = 0.0;
};
std::optional<Displacement> largest_displacement(const sim_ground_truth_t& before,
                                                 const sim_ground_truth_t& after,
                                                 const std::vector<std::string>& names);

}  // namespace ardop::experiments::tictactoe
