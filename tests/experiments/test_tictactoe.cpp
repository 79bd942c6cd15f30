// Tic-Tac-Toe game logic: the rules, and the perfect X proven against every
// line an opponent can play (exhaustively, X first and O first): it never
// loses, it converts every winnable position, it takes an immediate win, and
// the simulated opponents behave as specified.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <set>

#include "ardop/experiments/tictactoe.hpp"

namespace {

using namespace ardop::experiments::tictactoe;

TEST(TicTacToe, RulesFindWinsDrawsAndTurns) {
  EXPECT_EQ(Board::parse("XXXOO....").outcome(), Outcome::kXWins);
  EXPECT_EQ(Board::parse("XO.XO.X..").outcome(), Outcome::kXWins);
  EXPECT_EQ(Board::parse("OX.XO.X.O").outcome(), Outcome::kOWins);
  EXPECT_EQ(Board::parse("XOXXOOOXX").outcome(), Outcome::kDraw);
  EXPECT_EQ(Board::parse("X...O....").outcome(), Outcome::kOngoing);
  EXPECT_EQ(Board::parse("X...O....").to_move(Mark::kX), Mark::kX);
  EXPECT_EQ(Board::parse("X........").to_move(Mark::kX), Mark::kO);
  EXPECT_EQ(Board::parse("XX.......").to_move(Mark::kX), Mark::kEmpty);  // impossible counts
  EXPECT_EQ(Board::parse("X...O....").to_grid(), "X . .\n. O .\n. . .\n");
  EXPECT_THROW(Board::parse("X..O"), std::invalid_argument);
  EXPECT_THROW(Board::parse("X..O..Z.."), std::invalid_argument);
  Board board;
  EXPECT_TRUE(board.place(4, Mark::kX));
  EXPECT_FALSE(board.place(4, Mark::kO));  // taken: unchanged
  EXPECT_FALSE(board.place(9, Mark::kO));
  EXPECT_FALSE(board.place(-1, Mark::kO));
  EXPECT_EQ(board.to_string(), "....X....");
}

TEST(TicTacToe, EmptyBoardIsADrawWithPerfectPlay) {
  EXPECT_EQ(evaluate(Board(), Mark::kX).score, 0);
  EXPECT_EQ(evaluate(Board(), Mark::kO).score, 0);
}

// Every line an opponent can play against the perfect X, from the position
// given: returns the number of complete games and counts outcomes.
struct Tally {
  long games = 0, x_wins = 0, draws = 0, o_wins = 0;
};
void explore(const Board& board, Mark turn, Tally& tally) {
  if (board.outcome() != Outcome::kOngoing) {
    ++tally.games;
    tally.x_wins += board.outcome() == Outcome::kXWins;
    tally.draws += board.outcome() == Outcome::kDraw;
    tally.o_wins += board.outcome() == Outcome::kOWins;
    return;
  }
  if (turn == Mark::kX) {
    const Value before = evaluate(board, Mark::kX);
    const int cell = perfect_move(board, Mark::kX);
    Board next = board;
    ASSERT_TRUE(next.place(cell, Mark::kX)) << board.to_string();
    // The move keeps the position's value: a forced win stays forced, never worse.
    const Value after = evaluate(next, Mark::kO);
    EXPECT_EQ(-after.score, before.score) << board.to_string() << " cell " << cell;
    explore(next, Mark::kO, tally);
    return;
  }
  for (int cell : board.empty_cells()) {
    Board next = board;
    next.place(cell, Mark::kO);
    explore(next, Mark::kX, tally);
  }
}

TEST(TicTacToe, PerfectXNeverLosesAgainstAnyOpponentLineWhenXStarts) {
  Tally tally;
  explore(Board(), Mark::kX, tally);
  std::printf("X first: %ld opponent lines, X wins %ld, draws %ld, O wins %ld\n", tally.games,
              tally.x_wins, tally.draws, tally.o_wins);
  EXPECT_EQ(tally.o_wins, 0);
  EXPECT_GT(tally.games, 0);
  EXPECT_GT(tally.x_wins, tally.draws);  // most O lines are mistakes X punishes
}

TEST(TicTacToe, PerfectXNeverLosesAgainstAnyOpponentLineWhenOStarts) {
  Tally tally;
  explore(Board(), Mark::kO, tally);
  std::printf("O first: %ld opponent lines, X wins %ld, draws %ld, O wins %ld\n", tally.games,
              tally.x_wins, tally.draws, tally.o_wins);
  EXPECT_EQ(tally.o_wins, 0);
  EXPECT_GT(tally.x_wins, 0);
  EXPECT_GT(tally.draws, 0);
}

TEST(TicTacToe, PerfectXWinsEveryWinnablePositionAndTakesImmediateWins) {
  // Every position reachable by any play of both sides, X to move.
  long checked = 0, immediate = 0;
  std::function<void(const Board&, Mark)> visit = [&](const Board& board, Mark turn) {
    if (board.outcome() != Outcome::kOngoing) return;
    if (turn == Mark::kX) {
      ++checked;
      const Value value = evaluate(board, Mark::kX);
      const int cell = perfect_move(board, Mark::kX);
      bool can_win_now = false;
      for (int c : board.empty_cells()) {
        Board b = board;
        b.place(c, Mark::kX);
        can_win_now = can_win_now || b.outcome() == Outcome::kXWins;
      }
      Board next = board;
      next.place(cell, Mark::kX);
      if (can_win_now) {
        ++immediate;
        EXPECT_EQ(next.outcome(), Outcome::kXWins) << board.to_string();
      }
      if (value.score > 0) {
        // Play the game out against the best defence: X wins.
        Board game = next;
        Mark side = Mark::kO;
        while (game.outcome() == Outcome::kOngoing) {
          game.place(perfect_move(game, side), side);
          side = opponent_of(side);
        }
        EXPECT_EQ(game.outcome(), Outcome::kXWins) << board.to_string();
      }
    }
    for (int c : board.empty_cells()) {
      Board next = board;
      next.place(c, turn);
      visit(next, opponent_of(turn));
    }
  };
  visit(Board(), Mark::kX);
  visit(Board(), Mark::kO);
  EXPECT_GT(checked, 1000);
  EXPECT_GT(immediate, 100);
}

TEST(TicTacToe, PerfectAgainstPerfectIsAlwaysADraw) {
  for (Mark first : {Mark::kX, Mark::kO}) {
    PerfectOpponent o(1);
    const GameRecord game = play_game(o, first);
    EXPECT_EQ(game.outcome, Outcome::kDraw);
    EXPECT_EQ(game.moves.size(), 9u);
    EXPECT_TRUE(game.error.empty());
  }
}

TEST(TicTacToe, RandomOpponentNeverWinsAndLegalMovesOnly) {
  int x_wins = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    auto o = make_opponent("random", seed);
    const GameRecord game = play_game(*o, seed % 2 ? Mark::kX : Mark::kO);
    EXPECT_TRUE(game.error.empty()) << game.error;
    EXPECT_NE(game.outcome, Outcome::kOWins) << "seed " << seed;
    EXPECT_NE(game.outcome, Outcome::kOngoing);
    x_wins += game.outcome == Outcome::kXWins;
  }
  EXPECT_GT(x_wins, 100);  // a random human loses most games
}

TEST(TicTacToe, PerfectOpponentVariesItsGamesAndNeverLoses) {
  std::set<std::vector<int>> games;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    PerfectOpponent o(seed);
    const GameRecord game = play_game(o, seed % 2 ? Mark::kX : Mark::kO);
    EXPECT_EQ(game.outcome, Outcome::kDraw) << "seed " << seed;
    EXPECT_TRUE(game.error.empty()) << game.error;
    games.insert(game.moves);
  }
  EXPECT_GT(games.size(), 20u);  // not one game repeated
}

TEST(TicTacToe, PerfectMovesAreTheEquallyGoodOnes) {
  // The empty board: every opening draws with perfect play.
  EXPECT_EQ(perfect_moves(Board(), Mark::kX).size(), 9u);
  // X in a corner: O draws only in the centre.
  Board corner;
  corner.place(0, Mark::kX);
  EXPECT_EQ(perfect_moves(corner, Mark::kO), std::vector<int>{4});
  EXPECT_EQ(perfect_move(corner, Mark::kO), 4);
  // A finished game has no move.
  Board won;
  for (int c : {0, 1, 2}) won.place(c, Mark::kX);
  EXPECT_TRUE(perfect_moves(won, Mark::kO).empty());
}

TEST(TicTacToe, SameSeedSameGames) {
  auto a = make_opponent("random", 7), b = make_opponent("random", 7);
  EXPECT_EQ(play_game(*a, Mark::kO).moves, play_game(*b, Mark::kO).moves);
}

TEST(TicTacToe, ScriptOpponentPlaysItsCellsAndExplainsWhenItCannot) {
  // O opens in a corner, then plays the edges: X answers and wins or draws.
  auto o = make_opponent("script:0,1,5,6", 0);
  EXPECT_EQ(o->name(), "script:0,1,5,6");
  const GameRecord game = play_game(*o, Mark::kO);
  ASSERT_FALSE(game.moves.empty());
  EXPECT_EQ(game.moves[0], 0);
  EXPECT_NE(game.outcome, Outcome::kOWins);

  auto taken = make_opponent("script:4,4", 0);  // O names the same cell twice
  const GameRecord bad = play_game(*taken, Mark::kO);
  EXPECT_NE(bad.error.find("names cell 4, which is taken"), std::string::npos) << bad.error;
  EXPECT_EQ(bad.outcome, Outcome::kOngoing);

  auto short_script = make_opponent("script:0", 0);
  const GameRecord out = play_game(*short_script, Mark::kO);
  EXPECT_NE(out.error.find("no move left"), std::string::npos) << out.error;
}

TEST(TicTacToe, OpponentSpecificationsAreValidated) {
  EXPECT_EQ(make_opponent("perfect", 0)->name(), "perfect");
  EXPECT_THROW(make_opponent("smart", 0), std::invalid_argument);
  EXPECT_THROW(make_opponent("script:", 0), std::invalid_argument);
  EXPECT_THROW(make_opponent("script:1,9", 0), std::invalid_argument);
  EXPECT_THROW(make_opponent("script:1,,2", 0), std::invalid_argument);
  EXPECT_THROW(make_opponent("script:a", 0), std::invalid_argument);
}

}  // namespace
