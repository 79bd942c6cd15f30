// Tic-Tac-Toe rules, exhaustive minimax and the simulated opponents (tictactoe.hpp).
#include "ardop/experiments/tictactoe.hpp"

#include <map>

namespace ardop::experiments::tictactoe {
namespace {

constexpr int kLines[8][3] = {{0, 1, 2}, {3, 4, 5}, {6, 7, 8}, {0, 3, 6},
                              {1, 4, 7}, {2, 5, 8}, {0, 4, 8}, {2, 4, 6}};

// Better for the player to move: a higher score; at equal score a quicker win
// or a slower loss (draws are equal).
bool better_value(const Value& candidate, const Value& best) {
  if (candidate.score != best.score) return candidate.score > best.score;
  if (candidate.score > 0) return candidate.plies < best.plies;
  if (candidate.score < 0) return candidate.plies > best.plies;
  return false;
}

// Negamax over the whole game tree (5478 legal positions), memoised.
Value negamax(const Board& board, Mark player, std::map<std::pair<std::string, int>, Value>& memo) {
  const Outcome outcome = board.outcome();
  if (outcome == Outcome::kDraw) return {0, 0};
  if (outcome != Outcome::kOngoing) return {-1, 0};  // the previous move won: player lost
  const auto key = std::make_pair(board.to_string(), static_cast<int>(player));
  if (auto it = memo.find(key); it != memo.end()) return it->second;
  Value best{-2, 0};
  for (int cell : board.empty_cells()) {
    Board next = board;
    next.place(cell, player);
    const Value reply = negamax(next, opponent_of(player), memo);
    const Value mine{-reply.score, reply.plies + 1};
    if (better_value(mine, best)) best = mine;
  }
  memo[key] = best;
  return best;
}

std::map<std::pair<std::string, int>, Value>& shared_memo() {
  static std::map<std::pair<std::string, int>, Value> memo;
  return memo;
}

}  // namespace

Mark opponent_of(Mark mark) {
  return mark == Mark::kX ? Mark::kO : mark == Mark::kO ? Mark::kX : Mark::kEmpty;
}

char to_char(Mark mark) {
  return mark == Mark::kX ? 'X' : mark == Mark::kO ? 'O' : '.';
}

const char* to_string(Outcome outcome) {
  switch (outcome) {
    case Outcome::kOngoing:
      return "ongoing";
    case Outcome::kXWins:
      return "X wins";
    case Outcome::kOWins:
      return "O wins";
    case Outcome::kDraw:
      return "draw";
  }
  return "?";
}

Board Board::parse(const std::string& text) {
  if (text.size() != kCellCount) {
    throw std::invalid_argument("board '" + text + "': must be 9 characters of X, O and .");
  }
  Board board;
  for (int i = 0; i < kCellCount; ++i) {
    const char c = text[i];
    if (c == 'X' || c == 'x') {
      board.cells_[i] = Mark::kX;
    } else if (c == 'O' || c == 'o') {
      board.cells_[i] = Mark::kO;
    } else if (c != '.') {
      throw std::invalid_argument("board '" + text + "': cell " + std::to_string(i) + " is '" + c +
                                  "', not X, O or .");
    }
  }
  return board;
}

bool Board::place(int cell, Mark mark) {
  if (cell < 0 || cell >= kCellCount || cells_[cell] != Mark::kEmpty || mark == Mark::kEmpty) {
    return false;
  }
  cells_[cell] = mark;
  return true;
}

std::vector<int> Board::empty_cells() const {
  std::vector<int> cells;
  for (int i = 0; i < kCellCount; ++i) {
    if (cells_[i] == Mark::kEmpty) cells.push_back(i);
  }
  return cells;
}

int Board::count(Mark mark) const {
  int n = 0;
  for (Mark m : cells_) n += m == mark ? 1 : 0;
  return n;
}

Outcome Board::outcome() const {
  for (const auto& line : kLines) {
    const Mark m = cells_[line[0]];
    if (m != Mark::kEmpty && m == cells_[line[1]] && m == cells_[line[2]]) {
      return m == Mark::kX ? Outcome::kXWins : Outcome::kOWins;
    }
  }
  return count(Mark::kEmpty) == 0 ? Outcome::kDraw : Outcome::kOngoing;
}

Mark Board::to_move(Mark first) const {
  if (outcome() != Outcome::kOngoing) return Mark::kEmpty;
  const int mine = count(first), theirs = count(opponent_of(first));
  if (mine == theirs) return first;
  if (mine == theirs + 1) return opponent_of(first);
  return Mark::kEmpty;
}

std::string Board::to_string() const {
  std::string text;
  for (Mark m : cells_) text += to_char(m);
  return text;
}

std::string Board::to_grid() const {
  std::string grid;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      grid += to_char(cells_[row * 3 + col]);
      grid += col < 2 ? ' ' : '\n';
    }
  }
  return grid;
}

Value evaluate(const Board& board, Mark player) {
  return negamax(board, player, shared_memo());
}

std::vector<int> perfect_moves(const Board& board, Mark player) {
  std::vector<int> cells;
  if (board.outcome() != Outcome::kOngoing) return cells;
  Value best{-2, 0};
  for (int cell : board.empty_cells()) {
    Board next = board;
    next.place(cell, player);
    const Value reply = evaluate(next, opponent_of(player));
    const Value mine{-reply.score, reply.plies + 1};
    if (better_value(mine, best)) {
      best = mine;
      cells.clear();
    }
    if (!better_value(best, mine)) cells.push_back(cell);
  }
  return cells;
}

int perfect_move(const Board& board, Mark player) {
  const std::vector<int> cells = perfect_moves(board, player);
  return cells.empty() ? -1 : cells.front();
}

int RandomOpponent::choose(const Board& board, Mark) {
  const std::vector<int> cells = board.empty_cells();
  if (cells.empty()) {
    reason_ = "no empty cell";
    return -1;
  }
  return cells[std::uniform_int_distribution<size_t>(0, cells.size() - 1)(rng_)];
}

int PerfectOpponent::choose(const Board& board, Mark me) {
  const std::vector<int> cells = perfect_moves(board, me);
  if (cells.empty()) {
    reason_ = "the game is over";
    return -1;
  }
  return cells[std::uniform_int_distribution<size_t>(0, cells.size() - 1)(rng_)];
}

int ScriptOpponent::choose(const Board& board, Mark) {
  if (next_ >= cells_.size()) {
    reason_ = "the script has no move left (it lists " + std::to_string(cells_.size()) + ")";
    return -1;
  }
  const int cell = cells_[next_++];
  if (!board.is_empty(cell)) {
    reason_ = "the script's move " + std::to_string(next_) + " names cell " + std::to_string(cell) +
              ", which is taken";
    return -1;
  }
  return cell;
}

std::string ScriptOpponent::name() const {
  std::string text = "script:";
  for (size_t i = 0; i < cells_.size(); ++i) text += (i ? "," : "") + std::to_string(cells_[i]);
  return text;
}

std::unique_ptr<Opponent> make_opponent(const std::string& spec, uint64_t seed) {
  if (spec == "random") return std::make_unique<RandomOpponent>(seed);
  if (spec == "perfect") return std::make_unique<PerfectOpponent>(seed);
  if (spec.rfind("script:", 0) == 0) {
    std::vector<int> cells;
    const std::string list = spec.substr(7);
    size_t start = 0;
    while (start < list.size()) {
      size_t comma = list.find(',', start);
      if (comma == std::string::npos) comma = list.size();
      const std::string item = list.substr(start, comma - start);
      if (item.size() != 1 || item[0] < '0' || item[0] > '8') {
        throw std::invalid_argument("opponent '" + spec + "': '" + item +
                                    "' is not a cell 0..8 (cells row by row, e.g. script:4,0,8)");
      }
      cells.push_back(item[0] - '0');
      start = comma + 1;
    }
    if (cells.empty()) throw std::invalid_argument("opponent '" + spec + "': no cells");
    return std::make_unique<ScriptOpponent>(cells);
  }
  throw std::invalid_argument("opponent '" + spec +
                              "': must be random, perfect or script:CELL,CELL,... (cells 0..8)");
}

GameRecord play_game(Opponent& o_player, Mark first) {
  GameRecord record;
  record.first = first;
  Board board;
  Mark turn = first;
  while (board.outcome() == Outcome::kOngoing) {
    const int cell =
        turn == Mark::kX ? perfect_move(board, Mark::kX) : o_player.choose(board, turn);
    if (!board.place(cell, turn)) {
      record.error = turn == Mark::kO
                         ? "O (" + o_player.name() + ") cannot move: " + o_player.reason()
                         : "X found no move";
      break;
    }
    record.moves.push_back(cell);
    turn = opponent_of(turn);
  }
  record.outcome = board.outcome();
  record.final_board = board;
  return record;
}

}  // namespace ardop::experiments::tictactoe
