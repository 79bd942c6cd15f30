// The robot's side of the Tic-Tac-Toe experiment: trusted board reads, the
// referee and the head aim (tictactoe_play.hpp).
#include "ardop/experiments/tictactoe_play.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "ardop/experiments/experiment_logic.hpp"

namespace ardop::experiments::tictactoe {

std::optional<Board> board_from_codes(const std::array<int8_t, kCellCount>& codes) {
  Board board;
  for (int i = 0; i < kCellCount; ++i) {
    switch (codes[i]) {
      case 0:
        break;
      case 1:
        board.place(i, Mark::kX);
        break;
      case 2:
        board.place(i, Mark::kO);
        break;
      default:
        return std::nullopt;
    }
  }
  return board;
}

std::optional<Board> StableBoardReader::add(const Board& board, bool complete) {
  if (!complete) {
    run_ = 0;
    return std::nullopt;
  }
  run_ = (run_ > 0 && board == last_) ? run_ + 1 : 1;
  last_ = board;
  if (run_ < required_) return std::nullopt;
  run_ = 0;  // the next trusted read needs a new run
  return board;
}

BoardChange compare_boards(const Board& expected, const Board& seen, Mark mover) {
  BoardChange out;
  std::string differences;
  int placed = 0, other = 0;
  for (int i = 0; i < kCellCount; ++i) {
    const Mark was = expected.at(i), now = seen.at(i);
    if (was == now) continue;
    const std::string where = "cell " + std::to_string(i) + " (row " + std::to_string(row_of(i)) +
                              ", col " + std::to_string(col_of(i)) + ")";
    std::string what;
    if (was == Mark::kEmpty && now == mover) {
      ++placed;
      out.cell = i;
      what = std::string("new ") + to_char(now);
    } else {
      ++other;
      if (was == Mark::kEmpty)
        what = std::string("unexpected ") + to_char(now);
      else if (now == Mark::kEmpty)
        what = std::string(1, to_char(was)) + " gone";
      else
        what = std::string(1, to_char(was)) + " became " + to_char(now);
    }
    differences += (differences.empty() ? "" : "; ") + where + ": " + what;
  }
  if (placed == 0 && other == 0) return out;
  if (placed == 1 && other == 0) {
    out.change = Change::kPlaced;
    return out;
  }
  out.change = Change::kIllegal;
  out.cell = -1;
  out.reason =
      (placed > 1 ? std::to_string(placed) + " new " + to_char(mover) + " at once; " : "") +
      differences;
  return out;
}

GameLoop::GameLoop(Mark first)
    : phase_(first == Mark::kX ? Phase::kRobotToMove : Phase::kHumanToMove) {
  if (phase_ == Phase::kRobotToMove) robot_cell_ = perfect_move(board_, Mark::kX);
}

void GameLoop::start_robot_move() {
  if (phase_ == Phase::kRobotToMove) phase_ = Phase::kRobotPlacing;
}

void GameLoop::fail(const std::string& reason) {
  if (phase_ == Phase::kOver || phase_ == Phase::kError) return;
  phase_ = Phase::kError;
  error_ = reason;
}

void GameLoop::after_move() {
  if (board_.outcome() != Outcome::kOngoing) {
    phase_ = Phase::kOver;
    robot_cell_ = -1;
    return;
  }
  if (phase_ == Phase::kHumanToMove) {
    phase_ = Phase::kRobotToMove;
    robot_cell_ = perfect_move(board_, Mark::kX);
  } else {
    phase_ = Phase::kHumanToMove;
    robot_cell_ = -1;
  }
}

bool GameLoop::observe(const Board& seen) {
  if (phase_ != Phase::kHumanToMove && phase_ != Phase::kRobotPlacing) {
    // Between moves (the robot has not started, or the game ended) the board must not change.
    if (phase_ == Phase::kRobotToMove && !(seen == board_)) {
      fail("the board changed while the robot was to move: " +
           compare_boards(board_, seen, Mark::kX).reason);
    }
    return false;
  }
  const Mark mover = phase_ == Phase::kHumanToMove ? Mark::kO : Mark::kX;
  const BoardChange change = compare_boards(board_, seen, mover);
  switch (change.change) {
    case Change::kNone:
      return false;
    case Change::kIllegal:
      fail(std::string(phase_ == Phase::kHumanToMove
                           ? "illegal human move: "
                           : "the robot's X is not where it was placed: ") +
           change.reason);
      return false;
    case Change::kPlaced:
      if (phase_ == Phase::kRobotPlacing && change.cell != robot_cell_) {
        fail("misplaced X: meant for cell " + std::to_string(robot_cell_) + ", seen in cell " +
             std::to_string(change.cell));
        return false;
      }
      board_.place(change.cell, mover);
      moves_.push_back(change.cell);
      after_move();
      return true;
  }
  return false;
}

bool await_move(GameLoop& game, const std::string& what, double timeout_s,
                const std::function<double()>& now_s, const BoardRead& read) {
  const GameLoop::Phase waiting = game.phase();
  if (waiting != GameLoop::Phase::kHumanToMove && waiting != GameLoop::Phase::kRobotPlacing)
    return false;
  const double give_up_s = now_s() + timeout_s;
  int unchanged = 0;
  std::string last_failure;
  for (;;) {
    const double left_s = give_up_s - now_s();
    if (left_s <= 0) break;
    std::string why;
    const std::optional<Board> seen = read(left_s, &why);
    if (!seen) {
      last_failure = why.empty() ? "no reason given" : why;
      // A read that gave up with time left (the stack failed, a stop): no use waiting on.
      if (give_up_s - now_s() > 0) break;
      continue;
    }
    game.observe(*seen);
    if (game.phase() != waiting) return game.phase() != GameLoop::Phase::kError;
    ++unchanged;
  }
  char waited[64];
  std::snprintf(waited, sizeof waited, "%.1f s", timeout_s);
  std::string reason = what + " was not seen in " + waited + ": ";
  if (unchanged > 0) {
    reason += std::to_string(unchanged) + " trusted read" + (unchanged == 1 ? "" : "s") +
              " showed the board unchanged (" + game.board().to_string() + ")";
    if (!last_failure.empty()) reason += "; the last read: " + last_failure;
  } else {
    reason += last_failure.empty() ? "no board read" : last_failure;
  }
  game.fail(reason);
  return false;
}

const char* to_string(GameLoop::Phase phase) {
  switch (phase) {
    case GameLoop::Phase::kHumanToMove:
      return "human to move";
    case GameLoop::Phase::kRobotToMove:
      return "robot to move";
    case GameLoop::Phase::kRobotPlacing:
      return "robot placing";
    case GameLoop::Phase::kOver:
      return "over";
    case GameLoop::Phase::kError:
      return "error";
  }
  return "?";
}

std::string check_placement(const scene::Board& board, double token_thickness_m, int cell,
                            const Eigen::Vector3d& position_m,
                            const Eigen::Quaterniond& orientation) {
  char text[200];
  const Eigen::Vector3d centre = board.cell_center(row_of(cell), col_of(cell));
  const double across = (position_m - centre).head<2>().norm();
  const double height = position_m.z() - (board.top_z + 0.5 * token_thickness_m);
  const Eigen::Vector3d up = orientation.normalized() * Eigen::Vector3d::UnitZ();
  const double tilt = std::acos(std::clamp(std::fabs(up.z()), 0.0, 1.0));
  if (across > kPlaceTolerance_m) {
    std::snprintf(text, sizeof text, "%.1f cm from the centre of cell %d (tolerance %.1f cm)",
                  100 * across, cell, 100 * kPlaceTolerance_m);
    return text;
  }
  if (std::fabs(height) > kRestTolerance_m) {
    std::snprintf(text, sizeof text,
                  "not lying on the board in cell %d: %.1f mm %s the resting height", cell,
                  1000 * std::fabs(height), height > 0 ? "above" : "below");
    return text;
  }
  if (tilt > kTiltTolerance_rad) {
    std::snprintf(text, sizeof text, "tilted %.0f degrees in cell %d", tilt * 180 / M_PI, cell);
    return text;
  }
  return "";
}

motion::JointVector rest_pose(ArmSide side) {
  motion::JointVector q;
  q << 1.3, -2.2, 2.6, 0.0, 0.0, 0.0;
  if (side == ArmSide::kRight) {
    q[0] = -q[0];
    q[3] = -q[3];
    q[5] = -q[5];
  }
  return q;
}

namespace {
double aim_error(const motion::HeadKinematics& head, const Eigen::Vector3d& target, double pan,
                 double tilt) {
  const Eigen::Isometry3d cam = head.base_from_camera_optical(pan, tilt);
  const Eigen::Vector3d to = (target - cam.translation()).normalized();
  return std::acos(std::clamp(to.dot(cam.linear().col(2)), -1.0, 1.0));
}
}  // namespace

HeadAim aim_head_at(const motion::HeadKinematics& head, const Eigen::Vector3d& target) {
  const auto& limits = head.limits();
  const double pan_lo = limits[0].min_position, pan_hi = limits[0].max_position;
  const double tilt_lo = limits[1].min_position, tilt_hi = limits[1].max_position;
  // Coarse grid over the whole range, then a shrinking pattern search around the best.
  HeadAim best{pan_lo, tilt_lo, aim_error(head, target, pan_lo, tilt_lo)};
  constexpr int kGrid = 36;
  for (int i = 0; i <= kGrid; ++i) {
    for (int j = 0; j <= kGrid; ++j) {
      const double pan = pan_lo + (pan_hi - pan_lo) * i / kGrid;
      const double tilt = tilt_lo + (tilt_hi - tilt_lo) * j / kGrid;
      const double e = aim_error(head, target, pan, tilt);
      if (e < best.error_rad) best = {pan, tilt, e};
    }
  }
  for (double step = std::max(pan_hi - pan_lo, tilt_hi - tilt_lo) / kGrid; step > 1e-7;
       step *= 0.5) {
    bool improved = true;
    while (improved) {
      improved = false;
      for (const auto& [dp, dt] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const double pan = std::clamp(best.pan_rad + dp * step, pan_lo, pan_hi);
        const double tilt = std::clamp(best.tilt_rad + dt * step, tilt_lo, tilt_hi);
        const double e = aim_error(head, target, pan, tilt);
        if (e < best.error_rad - 1e-12) {
          best = {pan, tilt, e};
          improved = true;
        }
      }
    }
  }
  return best;
}

GameView game_view(const scene::Scene& scene, double supply_near_m) {
  const scene::Board& board = *scene.board;
  Eigen::AlignedBox3d span;
  for (double sx : {-0.5, 0.5}) {
    for (double sy : {-0.5, 0.5}) {
      span.extend(board.to_base(Eigen::Vector2d(sx * board.size.x(), sy * board.size.y())));
    }
  }
  const Eigen::Vector3d supply = scene.x_supply->position;
  const Eigen::AlignedBox2d sheet(span.min().head<2>(), span.max().head<2>());
  GameView view;
  view.with_supply = sheet.exteriorDistance(Eigen::Vector2d(supply.head<2>())) <= supply_near_m;
  if (view.with_supply) span.extend(supply);
  view.target_m = span.center();
  return view;
}

std::optional<Eigen::Vector3d> handed_over_x(const detections_t& detections,
                                             const Eigen::Vector3d& expected_m, double radius_m) {
  std::optional<Eigen::Vector3d> best;
  double best_distance = radius_m;
  const int n = std::min<int>(
      detections.num_detections,
      static_cast<int>(std::min(
          {detections.class_name.size(), detections.position.size(), detections.cell.size()})));
  for (int i = 0; i < n; ++i) {
    if (detections.class_name[i] != "token_x" || detections.cell[i] >= 0) continue;
    const Eigen::Vector3d p(detections.position[i][0], detections.position[i][1],
                            detections.position[i][2]);
    if (!p.allFinite()) continue;
    const double distance = (p - expected_m).norm();
    if (distance <= best_distance) {
      best_distance = distance;
      best = p;
    }
  }
  return best;
}

double grasp_open_gap(double side_m, double clearance_m) {
  return std::sqrt(2.0) * side_m + 2.0 * clearance_m;
}

std::vector<Eigen::Vector3d> approach_candidates(const Eigen::Vector3d& down,
                                                 const std::vector<double>& tilts_rad,
                                                 int azimuths) {
  const Eigen::Vector3d axis = down.normalized();
  // Two directions perpendicular to the axis.
  const Eigen::Vector3d any =
      std::fabs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = axis.cross(any).normalized(), v = axis.cross(u);
  std::vector<Eigen::Vector3d> out{axis};
  for (double tilt : tilts_rad) {
    if (!(tilt > 0)) continue;
    for (int k = 0; k < azimuths; ++k) {
      const double phi = 2.0 * M_PI * k / azimuths;
      out.push_back(
          (std::cos(tilt) * axis + std::sin(tilt) * (std::cos(phi) * u + std::sin(phi) * v))
              .normalized());
    }
  }
  return out;
}

std::vector<DescentCandidate> descent_candidates(const Eigen::Vector3d& down,
                                                 const std::vector<double>& heights_m,
                                                 const std::vector<double>& tilts_rad,
                                                 int azimuths) {
  std::vector<DescentCandidate> out;
  const std::vector<Eigen::Vector3d> approaches = approach_candidates(down, tilts_rad, azimuths);
  for (double height : heights_m) {
    if (!(height > 0)) continue;
    for (const Eigen::Vector3d& approach : approaches) out.push_back({height, approach});
  }
  return out;
}

double tilted_fingers_drop(const GripperDescription& gripper, double gap_m, double tilt_rad) {
  const double across = 0.5 * gripper.finger_width;
  const double along = 0.5 * gap_m + gripper.finger_thickness;
  return std::hypot(across, along) * std::sin(std::fabs(tilt_rad));
}

Box arm_rest_box(const motion::ArmKinematics& arm, const motion::JointVector& q, double tip_m,
                 double grow_m, double floor_z) {
  motion::ArmFrames frames;
  arm.frames(q, frames);
  Eigen::AlignedBox3d bounds;
  for (const Eigen::Isometry3d& frame : frames.base_from_frame) bounds.extend(frame.translation());
  const Eigen::Isometry3d& hand = frames.base_from_frame.back();
  bounds.extend(hand.translation() + tip_m * hand.linear().col(2));
  Box box{bounds.min() - Eigen::Vector3d::Constant(grow_m),
          bounds.max() + Eigen::Vector3d::Constant(grow_m)};
  box.min_m.z() = std::max(box.min_m.z(), floor_z);
  box.max_m.z() = std::max(box.max_m.z(), box.min_m.z());
  return box;
}

std::string score_tokens(const sim_ground_truth_t& truth, const scene::Board& board,
                         double token_thickness_m, const Eigen::Vector3d& supply_m,
                         const std::vector<std::pair<std::string, int>>& on_board) {
  for (size_t k = 0; k < on_board.size(); ++k) {
    const auto& [name, cell] = on_board[k];
    const bool robots_x = k + 1 == on_board.size();
    const std::optional<Eigen::Isometry3d> pose = object_pose(truth, name);
    std::string problem = "token " + name + " is not in the ground truth";
    if (pose) {
      const Eigen::Vector3d position = pose->translation();
      problem = check_placement(board, token_thickness_m, cell, position,
                                Eigen::Quaterniond(pose->linear()));
      if (!problem.empty() && robots_x && (position - supply_m).norm() < 0.01)
        problem = "failed grasp: the X token is still at x_supply";
      if (!problem.empty()) {
        char at[64];
        std::snprintf(at, sizeof at, " (it lies at (%.3f, %.3f, %.3f) m)", position.x(),
                      position.y(), position.z());
        problem += at;
      }
    }
    if (!problem.empty()) {
      return (robots_x ? "misplaced X (true pose): "
                       : "the arm disturbed " + name + " (true pose): ") +
             problem;
    }
  }
  return "";
}

std::optional<Displacement> largest_displacement(const sim_ground_truth_t& before,
                                                 const sim_ground_truth_t& after,
                                                 const std::vector<std::string>& names) {
  std::optional<Displacement> largest;
  for (const std::string& name : names) {
    const auto a = object_pose(before, name), b = object_pose(after, name);
    if (!a || !b) continue;
    const double d = (b->translation() - a->translation()).norm();
    if (!largest || d > largest->distance_m) largest = Displacement{name, d};
  }
  return largest;
}

}  // namespace ardop::experiments::tictactoe
