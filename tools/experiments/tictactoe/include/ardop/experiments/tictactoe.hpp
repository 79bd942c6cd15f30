// Tic-Tac-Toe for the paper's experiment (section 3.3): the robot plays X with
// a perfect strategy (exhaustive minimax: never loses, wins whenever the
// position allows it, and wins as soon as it can); the human is O, simulated by
// an opponent (random, perfect, or a script of cells). Pure logic: the
// experiment program reads the board by vision and places tokens with the arms.
//
// Cells are numbered 0..8 as row * 3 + col in the scene's convention
// (services/scene, Board; also ardop-vision's board_cells): row 0 nearest the
// robot, col 0 on the robot's right. to_grid() prints row 0 first:
//   0 1 2    (nearest row, right to left)
//   3 4 5
//   6 7 8    (farthest row)
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace ardop::experiments::tictactoe {

enum class Mark : int8_t { kEmpty = 0, kX = 1, kO = 2 };
constexpr int kCellCount = 9;
Mark opponent_of(Mark mark);
char to_char(Mark mark);  // 'X', 'O', '.'

enum class Outcome { kOngoing, kXWins, kOWins, kDraw };
const char* to_string(Outcome outcome);

class Board {
 public:
  Board() { cells_.fill(Mark::kEmpty); }
  // From 9 characters 'X', 'O', '.' (row by row); throws std::invalid_argument.
  static Board parse(const std::string& text);

  Mark at(int cell) const { return cells_[cell]; }
  bool is_empty(int cell) const { return cells_[cell] == Mark::kEmpty; }
  // Places mark on an empty cell; false (board unchanged) if the cell is out of range or taken.
  bool place(int cell, Mark mark);
  std::vector<int> empty_cells() const;
  int count(Mark mark) const;
  Outcome outcome() const;
  // Whose turn it is, given who moved first; kEmpty once the game is over or the
  // counts are impossible for that order.
  Mark to_move(Mark first) const;
  std::string to_string() const;  // "XO.X....." (parse's format)
  std::string to_grid() const;    // three lines "X O ." for printing
  bool operator==(const Board& other) const { return cells_ == other.cells_; }

 private:
  std::array<Mark, kCellCount> cells_;
};

// The game value for `player` to move: +1 forced win, 0 draw, -1 forced loss
// (both sides perfect), and the distance to the end of the game in plies.
struct Value {
  int score;  // +1, 0, -1 for the player to move
  int plies;  // plies to the end with perfect play
};
// Memoised in one process-wide table: call from one thread.
Value evaluate(const Board& board, Mark player);

// The perfect move for `player`: keeps the best game value; among winning moves
// the quickest win, among losing (impossible for X from a fair start) the
// longest; ties broken by the lowest cell. -1 if the game is over.
int perfect_move(const Board& board, Mark player);
// Every move as good as the perfect one (same game value and length), in cell
// order; empty if the game is over.
std::vector<int> perfect_moves(const Board& board, Mark player);

// A simulated human.
class Opponent {
 public:
  virtual ~Opponent() = default;
  // The cell to play as `me`; the board is not over and has an empty cell.
  // Returns -1 if the opponent cannot move (a script that ran out or names a
  // taken cell; reason() says why).
  virtual int choose(const Board& board, Mark me) = 0;
  virtual std::string name() const = 0;
  // A new game starts (a script plays its cells from the first again).
  virtual void new_game() {}
  const std::string& reason() const { return reason_; }

 protected:
  std::string reason_;
};

class RandomOpponent : public Opponent {
 public:
  explicit RandomOpponent(uint64_t seed) : rng_(seed) {}
  int choose(const Board& board, Mark me) override;
  std::string name() const override { return "random"; }

 private:
  std::mt19937_64 rng_;
};

// Plays perfectly, choosing at random (seeded) among the equally good moves,
// so that a batch of games against it is not one game repeated.
class PerfectOpponent : public Opponent {
 public:
  explicit PerfectOpponent(uint64_t seed) : rng_(seed) {}
  int choose(const Board& board, Mark me) override;
  std::string name() const override { return "perfect"; }

 private:
  std::mt19937_64 rng_;
};

// Plays the listed cells in order (the human's moves of a scripted game).
class ScriptOpponent : public Opponent {
 public:
  explicit ScriptOpponent(std::vector<int> cells) : cells_(std::move(cells)) {}
  int choose(const Board& board, Mark me) override;
  std::string name() const override;
  void new_game() override { next_ = 0; }

 private:
  std::vector<int> cells_;
  size_t next_ = 0;
};

// "random", "perfect" or "script:4,0,8" (cells 0..8); throws std::invalid_argument
// with the accepted forms.
std::unique_ptr<Opponent> make_opponent(const std::string& spec, uint64_t seed);

struct GameRecord {
  std::vector<int> moves;  // cells in the order played, starting with `first`
  Mark first = Mark::kX;
  Outcome outcome = Outcome::kOngoing;
  std::string error;  // non-empty if the opponent could not move
  Board final_board;
};

// One game of the perfect X against an opponent playing O.
GameRecord play_game(Opponent& o_player, Mark first);

}  // namespace ardop::experiments::tictactoe
