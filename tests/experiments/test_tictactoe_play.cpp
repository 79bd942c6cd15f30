// The robot's side of the Tic-Tac-Toe experiment as pure logic: board reads
// trusted only when repeated, the referee accepting exactly one legal move at a
// time and naming every illegal one, whole games refereed against each
// simulated opponent, and the head aimed at a point.
#include <gtest/gtest.h>

#include <cmath>

#include "ardop/experiments/tictactoe_play.hpp"

namespace {

using namespace ardop::experiments::tictactoe;

Board with(const Board& board, int cell, Mark mark) {
  Board next = board;
  EXPECT_TRUE(next.place(cell, mark));
  return next;
}

}  // namespace

TEST(TicTacToePlay, CodesBecomeABoardAndBadCodesAreRefused) {
  const std::array<int8_t, 9> codes{2, 0, 1, 0, 0, 0, 0, 0, 2};
  const auto board = board_from_codes(codes);
  ASSERT_TRUE(board);
  EXPECT_EQ(board->to_string(), "O.X.....O");
  EXPECT_FALSE(board_from_codes({0, 0, 3, 0, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(board_from_codes({0, 0, -1, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(cell_of(2, 1), 7);
  EXPECT_EQ(row_of(7), 2);
  EXPECT_EQ(col_of(7), 1);
}

TEST(TicTacToePlay, ABoardIsTrustedOnlyAfterRepeatedCompleteReads) {
  StableBoardReader reader(3);
  const Board a = Board::parse("O........"), b = Board::parse("O...X....");
  EXPECT_FALSE(reader.add(a, true));
  EXPECT_FALSE(reader.add(a, true));
  EXPECT_FALSE(reader.add(b, true));  // a different read restarts the run
  EXPECT_FALSE(reader.add(b, true));
  EXPECT_FALSE(reader.add(b, false));  // an incomplete view breaks it too
  EXPECT_FALSE(reader.add(b, true));
  EXPECT_FALSE(reader.add(b, true));
  const auto trusted = reader.add(b, true);
  ASSERT_TRUE(trusted);
  EXPECT_EQ(*trusted, b);
  EXPECT_FALSE(reader.add(b, true));  // the next trusted read needs a new run
}

TEST(TicTacToePlay, CompareFindsOneMoveAndNamesEveryIllegalChange) {
  const Board known = Board::parse("O...X....");
  EXPECT_EQ(compare_boards(known, known, Mark::kO).change, Change::kNone);
  const BoardChange move = compare_boards(known, with(known, 8, Mark::kO), Mark::kO);
  EXPECT_EQ(move.change, Change::kPlaced);
  EXPECT_EQ(move.cell, 8);
  // Two Os at once.
  const BoardChange two =
      compare_boards(known, with(with(known, 8, Mark::kO), 2, Mark::kO), Mark::kO);
  EXPECT_EQ(two.change, Change::kIllegal);
  EXPECT_NE(two.reason.find("2 new O at once"), std::string::npos) << two.reason;
  // The human's X, a token gone, a token swapped.
  const BoardChange x = compare_boards(known, with(known, 8, Mark::kX), Mark::kO);
  EXPECT_EQ(x.change, Change::kIllegal);
  EXPECT_NE(x.reason.find("cell 8 (row 2, col 2): unexpected X"), std::string::npos) << x.reason;
  const BoardChange gone = compare_boards(known, Board::parse("O........"), Mark::kO);
  EXPECT_NE(gone.reason.find("cell 4 (row 1, col 1): X gone"), std::string::npos) << gone.reason;
  const BoardChange swapped = compare_boards(known, Board::parse("O...O...."), Mark::kO);
  EXPECT_NE(swapped.reason.find("X became O"), std::string::npos) << swapped.reason;
}

TEST(TicTacToePlay, TheLoopDetectsTheHumanMoveAndAnswersWithThePerfectX) {
  GameLoop game(Mark::kO);
  EXPECT_EQ(game.phase(), GameLoop::Phase::kHumanToMove);
  EXPECT_FALSE(game.observe(Board()));  // nothing yet
  EXPECT_EQ(game.phase(), GameLoop::Phase::kHumanToMove);
  const Board human = Board::parse("O........");
  EXPECT_TRUE(game.observe(human));
  EXPECT_EQ(game.phase(), GameLoop::Phase::kRobotToMove);
  EXPECT_EQ(game.robot_cell(), perfect_move(human, Mark::kX));
  EXPECT_EQ(game.robot_cell(), 4);  // the only non-losing answer to a corner is the centre
  game.start_robot_move();
  EXPECT_EQ(game.phase(), GameLoop::Phase::kRobotPlacing);
  EXPECT_FALSE(game.observe(human));  // not there yet
  EXPECT_TRUE(game.observe(with(human, 4, Mark::kX)));
  EXPECT_EQ(game.phase(), GameLoop::Phase::kHumanToMove);
  EXPECT_EQ(game.moves(), (std::vector<int>{0, 4}));
}

TEST(TicTacToePlay, AnIllegalHumanMoveEndsTheGameWithItsReason) {
  GameLoop game(Mark::kO);
  ASSERT_TRUE(game.observe(Board::parse("O........")));
  game.start_robot_move();
  ASSERT_TRUE(game.observe(Board::parse("O...X....")));
  // The human puts an O on the robot's X.
  EXPECT_FALSE(game.observe(Board::parse("O...O....")));
  EXPECT_EQ(game.phase(), GameLoop::Phase::kError);
  EXPECT_NE(game.error().find("illegal human move"), std::string::npos) << game.error();
  EXPECT_NE(game.error().find("X became O"), std::string::npos) << game.error();
  // An ended game ignores further reads and failures.
  EXPECT_FALSE(game.observe(Board::parse("O...X...O")));
  game.fail("later");
  EXPECT_EQ(game.error().find("later"), std::string::npos);
}

TEST(TicTacToePlay, AMisplacedXOrABoardChangedOutOfTurnIsAnError) {
  GameLoop misplaced(Mark::kX);
  EXPECT_EQ(misplaced.phase(), GameLoop::Phase::kRobotToMove);
  const int meant = misplaced.robot_cell();
  ASSERT_GE(meant, 0);
  misplaced.start_robot_move();
  EXPECT_FALSE(misplaced.observe(with(Board(), (meant + 1) % 9, Mark::kX)));
  EXPECT_EQ(misplaced.phase(), GameLoop::Phase::kError);
  EXPECT_NE(misplaced.error().find("misplaced X"), std::string::npos) << misplaced.error();

  GameLoop early(Mark::kX);
  EXPECT_FALSE(early.observe(Board::parse("O........")));  // the human moved before the robot
  EXPECT_EQ(early.phase(), GameLoop::Phase::kError);
  EXPECT_NE(early.error().find("while the robot was to move"), std::string::npos);

  GameLoop failed(Mark::kO);
  failed.fail("grasp failed at x_supply");
  EXPECT_EQ(failed.phase(), GameLoop::Phase::kError);
  EXPECT_EQ(failed.error(), "grasp failed at x_supply");
}

// Whole games through the referee against every opponent, both orders: the
// referee's robot never loses and the moves are the opponents' and perfect_move's.
TEST(TicTacToePlay, RefereedGamesNeverEndInALossForTheRobot) {
  for (Mark first : {Mark::kO, Mark::kX}) {
    for (const std::string spec : {"random", "perfect", "script:0,8,2,6,5"}) {
      for (uint64_t seed = 1; seed <= 20; ++seed) {
        auto opponent = make_opponent(spec, seed);
        GameLoop game(first);
        int guard = 0;
        while (game.phase() != GameLoop::Phase::kOver && game.phase() != GameLoop::Phase::kError &&
               ++guard < 40) {
          if (game.phase() == GameLoop::Phase::kHumanToMove) {
            const int cell = opponent->choose(game.board(), Mark::kO);
            if (cell < 0) {
              game.fail(opponent->reason());
              break;
            }
            game.observe(with(game.board(), cell, Mark::kO));
          } else {
            game.start_robot_move();
            game.observe(with(game.board(), game.robot_cell(), Mark::kX));
          }
        }
        if (game.phase() == GameLoop::Phase::kError) {
          // Only the script may run out (its cells taken by the robot).
          EXPECT_EQ(spec.rfind("script:", 0), 0u) << game.error();
          continue;
        }
        ASSERT_EQ(game.phase(), GameLoop::Phase::kOver) << spec << " seed " << seed;
        EXPECT_NE(game.outcome(), Outcome::kOWins) << spec << " seed " << seed;
        EXPECT_EQ(game.board().count(Mark::kO) + game.board().count(Mark::kX),
                  static_cast<int>(game.moves().size()));
      }
    }
  }
}

TEST(TicTacToePlay, TheHeadIsAimedAtAReachablePointAndClampedOtherwise) {
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  const ardop::motion::HeadKinematics head(robot);
  const Eigen::Vector3d target(0.27, 0.39, -0.76);
  const HeadAim aim = aim_head_at(head, target);
  EXPECT_LT(aim.error_rad, 1e-4);
  const Eigen::Isometry3d cam = head.base_from_camera_optical(aim.pan_rad, aim.tilt_rad);
  const Eigen::Vector3d to = (target - cam.translation()).normalized();
  EXPECT_GT(to.dot(cam.linear().col(2)), std::cos(1e-4));
  // Straight below the neck is beyond the tilt range: the nearest the limits allow.
  const HeadAim below = aim_head_at(head, Eigen::Vector3d(0.01, 0.0, -2.0));
  EXPECT_GT(below.error_rad, 0.1);
  EXPECT_GE(below.tilt_rad, head.limits()[1].min_position);
  EXPECT_LE(below.tilt_rad, head.limits()[1].max_position);
}

TEST(TicTacToePlay, APlacementCountsOnlyInsideItsCellFlatOnTheBoard) {
  const ardop::scene::Scene scene =
      ardop::scene::load_scene(ARDOP_SOURCE_DIR "/config/scenes/tictactoe.yaml");
  const ardop::scene::Board& board = *scene.board;
  const double t = scene.tokens.thickness;
  const Eigen::Vector3d rest = board.cell_center(2, 0) + Eigen::Vector3d(0, 0, 0.5 * t);
  const Eigen::Quaterniond flat(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  EXPECT_EQ(check_placement(board, t, cell_of(2, 0), rest, flat), "");
  EXPECT_EQ(
      check_placement(board, t, cell_of(2, 0), rest + Eigen::Vector3d(0.012, -0.012, 0), flat), "");
  const std::string off =
      check_placement(board, t, cell_of(2, 0), rest + Eigen::Vector3d(0, 0.025, 0), flat);
  EXPECT_NE(off.find("2.5 cm from the centre of cell 6"), std::string::npos) << off;
  // The right place, but another cell was meant.
  EXPECT_NE(check_placement(board, t, cell_of(2, 1), rest, flat), "");
  const std::string held =
      check_placement(board, t, cell_of(2, 0), rest + Eigen::Vector3d(0, 0, 0.02), flat);
  EXPECT_NE(held.find("not lying on the board"), std::string::npos) << held;
  const Eigen::Quaterniond tilted(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()));
  EXPECT_NE(check_placement(board, t, cell_of(2, 0), rest, tilted).find("tilted"),
            std::string::npos);
}

namespace {
// A fake clock for await_move: each read takes read_s of it.
struct ReadClock {
  double now_s = 100.0;
  double read_s = 1.5;
};
}  // namespace

// The human's O never shows (vision reads the board as it was, trusted, again
// and again): the wait ends at the timeout with what the reads showed, not an
// empty reason (2 games of --seed 12 ended with "...was seen: " and nothing).
TEST(TicTacToePlay, AMoveNeverSeenFailsSayingWhatTheReadsShowed) {
  GameLoop game;  // the human first
  ReadClock clock;
  int reads = 0;
  EXPECT_FALSE(await_move(
      game, "the human's O in cell 6", 15.0, [&] { return clock.now_s; },
      [&](double timeout_s, std::string*) -> std::optional<Board> {
        ++reads;
        clock.now_s += std::min(clock.read_s, timeout_s + 1e-6);
        return Board();  // trusted, and unchanged
      }));
  EXPECT_EQ(game.phase(), GameLoop::Phase::kError);
  EXPECT_EQ(reads, 10);
  EXPECT_EQ(game.error(),
            "the human's O in cell 6 was not seen in 15.0 s: 10 trusted reads showed the board "
            "unchanged (.........)");
}

// The last read timed out (no trusted read) after some unchanged ones; a
// read failing with no reason still says so.
TEST(TicTacToePlay, AMoveNeverSeenNamesTheLastFailedRead) {
  GameLoop game;
  ReadClock clock;
  int reads = 0;
  await_move(
      game, "the human's O in cell 8", 15.0, [&] { return clock.now_s; },
      [&](double timeout_s, std::string* why) -> std::optional<Board> {
        if (++reads <= 9) {
          clock.now_s += clock.read_s;
          return Board();
        }
        clock.now_s += timeout_s + 0.01;
        *why = "no trusted board read: timed out";
        return std::nullopt;
      });
  EXPECT_EQ(game.error(),
            "the human's O in cell 8 was not seen in 15.0 s: 9 trusted reads showed the board "
            "unchanged (.........); the last read: no trusted board read: timed out");
  GameLoop silent;
  clock.now_s = 0;
  await_move(
      silent, "the human's move", 2.0, [&] { return clock.now_s; },
      [&](double timeout_s, std::string*) -> std::optional<Board> {
        clock.now_s += timeout_s + 0.01;
        return std::nullopt;  // and no reason
      });
  EXPECT_EQ(silent.error(), "the human's move was not seen in 2.0 s: no reason given");
}

TEST(TicTacToePlay, AwaitMoveTakesTheMoveOrStopsAtAFailedStackOrAnIllegalBoard) {
  ReadClock clock;
  // Unchanged twice, then the O: the move is made and the robot is to move.
  GameLoop game;
  int reads = 0;
  EXPECT_TRUE(await_move(
      game, "the human's O in cell 4", 15.0, [&] { return clock.now_s; },
      [&](double, std::string*) -> std::optional<Board> {
        clock.now_s += clock.read_s;
        return ++reads < 3 ? Board() : Board::parse("....O....");
      }));
  EXPECT_EQ(game.phase(), GameLoop::Phase::kRobotToMove);
  EXPECT_EQ(reads, 3);
  // A read that fails with time left (the stack died): no waiting on.
  GameLoop dead;
  reads = 0;
  EXPECT_FALSE(await_move(
      dead, "the human's O in cell 4", 15.0, [&] { return clock.now_s; },
      [&](double, std::string* why) -> std::optional<Board> {
        ++reads;
        *why = "ardop-vision: no heartbeat";
        return std::nullopt;
      }));
  EXPECT_EQ(reads, 1);
  EXPECT_EQ(dead.error(),
            "the human's O in cell 4 was not seen in 15.0 s: ardop-vision: no heartbeat");
  // Two Os at once: the referee's reason, not a timeout.
  GameLoop illegal;
  EXPECT_FALSE(await_move(
      illegal, "the human's O in cell 4", 15.0, [&] { return clock.now_s; },
      [&](double, std::string*) -> std::optional<Board> { return Board::parse("O...O...."); }));
  EXPECT_EQ(illegal.phase(), GameLoop::Phase::kError);
  EXPECT_NE(illegal.error().find("illegal human move: 2 new O at once"), std::string::npos)
      << illegal.error();
}
