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
//    the camera's optical axis, within the head's joint limits.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "ardop/experiments/tictactoe.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/scene/scene.hpp"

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

}  // namespace ardop::experiments::tictactoe
