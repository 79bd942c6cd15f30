// ardop-tictactoe: the paper's Tic-Tac-Toe experiment (section 3.3). The robot
// reads the board by ardop-vision after each human move (ARDOP_DETECTIONS'
// board_cells, trusted after several agreeing frames), plays X with the perfect
// strategy of ardop_tictactoe (X never loses), finds the X token the human
// holds out near x_supply by vision (token_x) and takes it there, and places
// it in the chosen cell with the arm the scene assigns to it, through
// ardop-motion and ardop-controller. Every move of the arm is planned around
// vision's OctoMap, with contact allowed only with the X token (where it is
// taken, and the sheet under it where it is let go); every arrival over the
// supply or a cell and every departure is a vertical line.
//
// In simulation the human is --opponent random|perfect|script:CELLS acting
// through SIM_COMMAND: it lays an O token flat in a cell (a little off the
// centre and turned, as a hand would) and holds an X token up near x_supply
// (off it and turned) for the gripper to take. The scorer reads
// SIM_GROUND_TRUTH only to check where the tokens ended up, and which move of
// the arm pushed one; perception never uses it.
//
// Errors (each ends its game, counted in E, and the program exits 1): a board
// read that is not the board the game must have (a misread, or an illegal
// human move), an X misplaced (by vision or by the true pose), a token on the
// board disturbed out of its cell, a failed grasp, an X not seen in the hand,
// a plan or execution that failed. Last line:
//   tictactoe: N games, W won, D drawn, L lost, E errors
//
//   ardop-tictactoe --sim --fast --games 3 --opponent random
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "ardop/experiments/experiment_program.hpp"
#include "ardop/experiments/session.hpp"
#include "ardop/experiments/tictactoe.hpp"
#include "ardop/experiments/tictactoe_play.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/runtime/log.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/vision/vision_config.hpp"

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
// Every arrival over the supply or a cell and every departure is a vertical
// line between the token and this far straight over it; the moves between
// those points are planned around vision's map (the tokens on the board are
// in it), so they need no extra height (which costs a slow line each way).
// Over a cell: clear of the tokens on the board. Over the X in the hand: the
// gripper's collision capsule (its round end 3.5 cm beyond the fingertips)
// clear of the card's voxels by the planner's margin (at 4 cm it was not, and
// every grasp was refused). Over the X, when no approach plans from 6 cm, from
// 8 cm: the card held up to 5 mm high, with depth noise, can leave a voxel a
// centimetre over its centre, and then every tilted approach's capsule was
// within the margin of it (0.1-0.7 mm inside) while straight down put the
// upper arm in the shoulder bar (1 error in the first 6 games of --seed 21).
constexpr double kCellApproach_m = 0.06;
constexpr double kSupplyApproaches_m[] = {0.06, 0.08};
// Where the straight-down approach is out of reach (near the edge of the
// arm's reach, a token held off x_supply), the gripper tilts: these angles
// from vertical, in kApproachAzimuths directions each, in order. The arm's
// table reach was studied with approaches within 45 degrees (docs/workspace.md).
// A card held up in the air is taken with at most 0.5 rad: at 0.75 rad (43
// degrees) the fingers squeezed it askew and it fell (1 error in 20 games); a
// card laid on the sheet lets go at any of them.
constexpr double kCellTilts_rad[] = {0.25, 0.5, 0.75};
constexpr double kSupplyTilts_rad[] = {0.15, 0.25, 0.35, 0.5};
constexpr int kApproachAzimuths = 12;
// m between each finger and the card's corners: the fingers open around its
// diagonal (vision does not give its turn), and open as far to let it go (a
// turned card is held by its corners, up to its diagonal apart: the fingers
// must open past that to let go); no farther, so they stay over the cell.
constexpr double kFingerClearance_m = 0.005;
constexpr double kVelocityScale = 1.0;  // of the joint velocity limits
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
// The handed-over X is looked for this far around x_supply (a hand holds it
// roughly there), in kLookFrames frames of which kLookHits must show it.
constexpr double kSupplySearch_m = 0.08;
constexpr int kLookFrames = 4;
constexpr int kLookHits = 2;
constexpr double kLookTimeout_s = 10.0;
// Allowed contacts around a token (the X at the supply, the cell it goes to):
// the map's voxel and this much more beyond the gripper capsule's reach.
constexpr double kContactMargin_m = 0.005;
// Vision's self-filter remnants of the resting arm may be touched within the
// box around the arm at rest (arm_rest_box), grown by a link's radius, a
// voxel and the self-filter's padding (vision.yaml), down to kRestBoxFloor_m
// over the board: the tokens lie under it and the X is held up at x_supply,
// outside it (checked at start-up).
constexpr double kRestBoxFloor_m = 0.08;
// The simulated human holds the X up to this far off x_supply (m, each of x
// and y; half of it in z) and turned up to kHandTurn_rad: the robot takes it
// where vision sees it, not where the scene says.
constexpr double kHandOffset_m = 0.01;
constexpr double kHandTurn_rad = 0.5;
// A token a move of the arm pushed farther than this is logged with the move
// (diagnosis; the scorer's tolerance is check_placement's).
constexpr double kDisturbLog_m = 0.002;

struct Options {
  int games = 1;
  std::string opponent = "random";
  std::string first = "human";  // human | robot | alternate
  std::string scene_path = ARDOP_SOURCE_DIR "/config/scenes/tictactoe.yaml";
  int seed = 1;
  double camera_rate_hz = 5.0;
  bool ignore_map = false;
};

// Feeds ARDOP_DETECTIONS' board into a StableBoardReader while armed.
struct BoardWatch {
  bool active = false;
  int64_t after_utime = 0;  // frames taken before this do not count
  StableBoardReader reader{kTrustedReads};
  std::optional<Board> trusted;
  // Frames of the current read (read_board resets them): all, those without
  // the whole board in view, those with a cell code out of range.
  int64_t frames = 0, incomplete = 0, bad_codes = 0;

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
    const bool complete = d.board_found && d.board_complete;
    incomplete += !complete;
    trusted = reader.add(*board, complete);
  }
};

// A box of the map whose voxels some links may touch (plan_request_t's allowed contacts).
struct AllowedBox {
  std::string name;
  Eigen::Vector3d min_m, max_m;
  int8_t links = plan_request_t::LINK_GRIPPER;  // plan_request_t::LINK_* bits
};

// The robot: one arm moving tokens, the head looking at the board.
class Robot {
 public:
  // use_map: every move of the arm is planned around vision's OctoMap (the
  // table, the board, the tokens on it, the human's hand), with contact
  // allowed only with the X token in hand; off: --ignore-map.
  // hand_over_wait_s: at x_supply, before closing (a real human puts the token in).
  // self_filter_padding_m: ardop-vision's (vision.yaml), see rest_remnants().
  Robot(Session& session, const scene::Scene& scene, BoardWatch& watch, bool use_map,
        double hand_over_wait_s, double self_filter_padding_m)
      : session_(session),
        robot_(session.node().robot()),
        scene_(scene),
        watch_(watch),
        use_map_(use_map),
        hand_over_wait_s_(hand_over_wait_s),
        self_filter_padding_m_(self_filter_padding_m) {}

  // Called after every completed motion of the arm or the gripper with its
  // name (the scorer's per-move check in simulation).
  void after_each_move(std::function<void(const std::string&)> fn) { after_move_ = std::move(fn); }

  // The board as vision reads it now: a trusted read of frames after `after_utime`.
  std::optional<Board> read_board(int64_t after_utime, double timeout_s, std::string* why) {
    watch_.trusted.reset();
    watch_.reader.reset();
    watch_.frames = watch_.incomplete = watch_.bad_codes = 0;
    watch_.after_utime = after_utime;
    watch_.active = true;
    const bool ok = session_.wait_until([&] { return watch_.trusted.has_value(); }, timeout_s, why);
    watch_.active = false;
    if (!ok) {
      *why = "no trusted board read (" + std::to_string(watch_.frames) + " frames, " +
             std::to_string(watch_.incomplete) + " without the whole board in view, " +
             std::to_string(watch_.bad_codes) + " with bad cell codes; " +
             std::to_string(kTrustedReads) + " agreeing in a row needed): " + *why;
      return std::nullopt;
    }
    return watch_.trusted;
  }

  // The head on the game: the middle of the box spanning the board's
  // corners and x_supply, so one view holds the whole board and the X in the
  // human's hand (no head motion between reading the board and finding the X).
  // A supply farther than kSupplyNearBoard_m from the board's rectangle is
  // left out: the head then looks at the board alone (the whole board must be
  // in view) and turns to the supply to find the X.
  bool look_at_game(std::string* why) {
    const GameView view = game_view(scene_, kSupplyNearBoard_m);
    return look_at(view.target_m, view.with_supply ? "the board and x_supply" : "the board", why);
  }

  // The X token the human holds out, as vision sees it: the centre of the
  // token (vision gives its visible top), looked for around x_supply in the
  // game view, else with the head turned to x_supply (and back after).
  std::optional<Eigen::Vector3d> find_handed_x(std::string* why) {
    const Eigen::Vector3d expected = scene_.x_supply->position;
    auto observe = [&](std::string* reason) {
      const int64_t after = session_.now_utime();
      return session_.observe(
          [&](const detections_t& d) -> std::optional<Eigen::Vector3d> {
            if (d.utime < after) return std::nullopt;  // a frame from before the X was there
            return handed_over_x(d, expected, kSupplySearch_m);
          },
          "X token within " + std::to_string(static_cast<int>(kSupplySearch_m * 100)) +
              " cm of x_supply",
          kLookFrames, kLookHits, kLookTimeout_s, reason);
    };
    auto seen = observe(why);
    if (!seen && !session_.node().stopping()) {
      ARDOP_LOG_INFO("the handed-over X: not in the game view (%s); looking at x_supply",
                     why->c_str());
      if (!look_at(expected, "x_supply", why)) return std::nullopt;
      seen = observe(why);
      if (!look_at_game(why)) return std::nullopt;
    }
    if (!seen) {
      *why = "the handed-over X: " + *why;
      return std::nullopt;
    }
    const Eigen::Vector3d centre =
        seen->position_m - Eigen::Vector3d(0, 0, 0.5 * scene_.tokens.thickness);
    ARDOP_LOG_INFO("vision: the handed-over X at (%.3f, %.3f, %.3f) (%d frames, spread %.1f mm)",
                   centre.x(), centre.y(), centre.z(), seen->count, seen->spread_m * 1e3);
    return centre;
  }

  // Takes the X token where vision saw it (`x_at`, its centre) and lays it
  // in `cell`; the arm ends at rest.
  bool place_x(int cell, const Eigen::Vector3d& x_at, std::string* why) {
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
    const double grip = robot_.collision.gripper_extension - kTokenInsideTips_m;
    const double side_m = scene_.tokens.x_side;
    const double open_gap = grasp_open_gap(side_m, kFingerClearance_m);
    // Frame 6 origin for a token centre `c` held with the approach `a`.
    auto hold = [&](const Eigen::Vector3d& c, const Eigen::Vector3d& a) -> Eigen::Vector3d {
      return c - grip * a;
    };
    const Eigen::Vector3d cell_centre = board.cell_center(row_of(cell), col_of(cell));
    const Eigen::Vector3d token_at =
        cell_centre + Eigen::Vector3d(0, 0, 0.5 * scene_.tokens.thickness + kReleaseHeight_m);
    // A tilted gripper lets go higher, so its lowest finger corner is as
    // high over the sheet as a vertical gripper's tips.
    auto release_for = [&](const Eigen::Vector3d& a) -> Eigen::Vector3d {
      const double tilt = std::acos(std::clamp(-a.z(), -1.0, 1.0));
      return hold(token_at, a) +
             Eigen::Vector3d(0, 0, tilted_fingers_drop(robot_.gripper, open_gap, tilt));
    };
    const std::string in_cell = "cell " + std::to_string(cell);
    // Contacts the gripper may make with the map: the X where the human holds
    // it (its voxels stay in the map for a few frames after it is taken), and,
    // on the straight lines down to the release point and back up only, the
    // sheet in the cell (the collision capsule's round end reaches below the
    // fingertips; the fingers themselves stay kReleaseHeight_m over it).
    const AllowedBox at_supply = token_box("the X token at x_supply", x_at);
    const AllowedBox at_cell = cell_box("the sheet in " + in_cell, token_at);

    if (!gripper(open_gap, why)) return false;
    const auto take =
        plan_descent([&](const Eigen::Vector3d& a) { return hold(x_at, a); }, supply.approach,
                     {std::begin(kSupplyApproaches_m), std::end(kSupplyApproaches_m)},
                     {std::begin(kSupplyTilts_rad), std::end(kSupplyTilts_rad)}, {}, {at_supply},
                     "over the X token", why);
    if (!take || !descend(*take, {at_supply}, "the X token", why)) return false;
    if ((hand_over_wait_s_ > 0 && !session_.pause(hand_over_wait_s_, why)) || !gripper(0.0, why) ||
        !session_.pause(0.3, why) ||
        !line_to(take->above, {at_supply}, "lifting the X token", why)) {
      return false;
    }
    const auto lay = plan_descent(release_for, -Eigen::Vector3d::UnitZ(), {kCellApproach_m},
                                  {std::begin(kCellTilts_rad), std::end(kCellTilts_rad)},
                                  {at_supply}, {at_cell}, "over " + in_cell, why);
    return lay && descend(*lay, {at_cell}, in_cell, why) && gripper(open_gap, why) &&
           session_.pause(0.3, why) && line_to(lay->above, {at_cell}, "up from " + in_cell, why) &&
           rest(true, why);
  }

  // To the arm's rest between moves (rest_pose). avoid: around vision's map;
  // without, the straight joint path (the fallback: from the hanging start it
  // can run the open hand into the table's near edge).
  bool rest(bool avoid, std::string* why) {
    plan_request_t request{};
    request.goal_type = plan_request_t::GOAL_JOINTS;
    const motion::JointVector q = rest_pose(side_);
    for (int k = 0; k < kArmJointCount; ++k) request.joint_goal[k] = q[k];
    request.orientation[0] = 1;
    allow({}, &request);
    request.avoid_obstacles = avoid && use_map_;
    return move(request, "to rest", why);
  }

  // The box of rest_remnants() for `side` (public for the start-up check).
  Box rest_box(ArmSide side) {
    side_ = side;
    const AllowedBox box = rest_remnants();
    return {box.min_m, box.max_m};
  }

  // Opens the gripper and rests, after an error (best effort).
  void recover() {
    std::string ignored;
    gripper(grasp_open_gap(scene_.tokens.x_side, kFingerClearance_m), &ignored);
    rest(true, &ignored) || rest(false, &ignored);
  }

 private:
  bool look_at(const Eigen::Vector3d& target, const std::string& what, std::string* why) {
    const HeadAim aim = aim_head_at(motion::HeadKinematics(robot_), target);
    if (!session_.point_head(aim.pan_rad, aim.tilt_rad, 20.0, why)) {
      *why = "pointing the head at " + what + ": " + *why;
      return false;
    }
    return session_.pause(0.5, why);  // the true head settles behind the servo model
  }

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
    if (after_move_) after_move_(gap_m > 0 ? "opening the gripper" : "closing the gripper");
    return true;
  }

  // Plans through ardop-motion and executes.
  bool move(const plan_request_t& request, const std::string& what, std::string* why) {
    plan_response_t answer;
    std::string reason;
    if (!plan_to(request, &answer, &reason)) {
      *why = what + ": ardop-motion: " + reason;
      return false;
    }
    return run(answer, what, why);
  }

  // The map's voxels around a token the gripper may touch: its half diagonal,
  // a voxel and a margin around `centre` (LINK_GRIPPER only).
  AllowedBox token_box(const std::string& name, const Eigen::Vector3d& centre) const {
    const double half = 0.5 * std::sqrt(2.0) * scene_.tokens.x_side + scene_.octomap_resolution_m +
                        kContactMargin_m;
    const Eigen::Vector3d h = Eigen::Vector3d::Constant(half);
    return {name, centre - h, centre + h};
  }
  // The sheet under a token let go at `token_at`: as far around as the
  // gripper capsule reaches with the planner's margin (kContactMargin_m) and
  // two voxels (a voxel counts by its centre), from below the sheet up to a
  // voxel over it. Only the vertical lines to and from the release point
  // use it; the fingers themselves stay kReleaseHeight_m over the sheet.
  AllowedBox cell_box(const std::string& name, const Eigen::Vector3d& token_at) const {
    const double half =
        robot_.collision.gripper_radius + kContactMargin_m + 2 * scene_.octomap_resolution_m;
    const double top = scene_.board->top_z;
    return {name,
            Eigen::Vector3d(token_at.x() - half, token_at.y() - half,
                            top - robot_.collision.gripper_radius),
            Eigen::Vector3d(token_at.x() + half, token_at.y() + half,
                            top + scene_.tokens.thickness + scene_.octomap_resolution_m)};
  }
  // The serving arm's self-filter remnants around its rest (arm_rest_box):
  // grown by a link's radius, the self-filter's padding and a voxel; its
  // floor kRestBoxFloor_m over the board.
  AllowedBox rest_remnants() const {
    const CollisionDescription& c = robot_.collision;
    const double radius =
        std::max({c.shoulder_radius, c.upper_arm_radius, c.forearm_radius, c.gripper_radius});
    const Box box =
        arm_rest_box(motion::ArmKinematics(robot_, side_), rest_pose(side_), c.gripper_extension,
                     radius + self_filter_padding_m_ + scene_.octomap_resolution_m,
                     scene_.board->top_z + kRestBoxFloor_m);
    return {"self-filter remnants of the arm at rest", box.min_m, box.max_m,
            plan_request_t::LINK_SHOULDER | plan_request_t::LINK_UPPER_ARM |
                plan_request_t::LINK_FOREARM | plan_request_t::LINK_GRIPPER};
  }
  // Plans around the map (unless --ignore-map) with these contacts allowed,
  // and always the remnants around the arm's rest.
  void allow(std::vector<AllowedBox> boxes, plan_request_t* request) const {
    request->avoid_obstacles = use_map_;
    boxes.push_back(rest_remnants());
    request->num_allowed = static_cast<int8_t>(boxes.size());
    request->allowed_names.clear();
    request->allowed_min.clear();
    request->allowed_max.clear();
    request->allowed_links.clear();
    for (const AllowedBox& box : boxes) {
      request->allowed_names.push_back(box.name);
      request->allowed_min.push_back({box.min_m.x(), box.min_m.y(), box.min_m.z()});
      request->allowed_max.push_back({box.max_m.x(), box.max_m.y(), box.max_m.z()});
      request->allowed_links.push_back(box.links);
    }
  }

  // To a position with the gripper's z along `approach`: a joint-space path
  // planned around the obstacles of vision's map.
  plan_request_t reach_request(const Eigen::Vector3d& position, const Eigen::Vector3d& approach,
                               const std::vector<AllowedBox>& allowed) const {
    plan_request_t request{};
    request.goal_type = plan_request_t::GOAL_POSITION_APPROACH;
    for (int k = 0; k < 3; ++k) {
      request.position[k] = position[k];
      request.approach[k] = approach[k];
    }
    request.orientation[0] = 1;
    allow(allowed, &request);
    return request;
  }

  // A vertical descent onto a token: the gripper's approach `approach`, the
  // frame 6 origin `bottom` where it takes or lets go of the token, `above`
  // straight over it, and the planned reach to `above`.
  struct Descent {
    Eigen::Vector3d approach, bottom, above;
    plan_response_t reach;
  };

  // Plans the whole descent before anything moves: for each height of
  // approach_heights_m in order and each approach of approach_candidates
  // (straight down first, then tilted by `tilts`), the reach to `above` (that
  // height over the bottom), then the straight line down to
  // `bottom_of(approach)` (planned from the reach's end). The first whose both
  // parts plan wins; else the reasons of the straight-down approach and of
  // the first tilted one, from the first height.
  std::optional<Descent> plan_descent(
      const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& bottom_of,
      const Eigen::Vector3d& down, const std::vector<double>& approach_heights_m,
      const std::vector<double>& tilts, const std::vector<AllowedBox>& reach_allowed,
      const std::vector<AllowedBox>& line_allowed, const std::string& what, std::string* why) {
    std::string first_reason, first_tilted_reason;
    int tried = 0;
    for (const auto& [approach_m, approach] :
         descent_candidates(down, approach_heights_m, tilts, kApproachAzimuths)) {
      const bool tilted = approach != down.normalized();
      Descent d{approach, bottom_of(approach), Eigen::Vector3d::Zero(), {}};
      d.above = d.bottom + approach_m * Eigen::Vector3d::UnitZ();
      std::string reason = "nothing planned";
      ++tried;
      if (plan_to(reach_request(d.above, approach, reach_allowed), &d.reach, &reason)) {
        // The line down keeps the roll the reach chose (from its end joints).
        const auto q = last_point(d.reach.trajectory);
        const auto line_down =
            q ? line_request(d.bottom, line_allowed, what, q, &reason) : std::nullopt;
        plan_response_t line;
        if (line_down && plan_to(*line_down, &line, &reason)) {
          if (tilted || approach_m != approach_heights_m.front()) {
            ARDOP_LOG_INFO("%s: the gripper tilted %.0f degrees, from %.0f cm over (first: %s)",
                           what.c_str(), std::acos(approach.dot(down.normalized())) * 180 / M_PI,
                           approach_m * 100, first_reason.c_str());
          }
          return d;
        }
      }
      ARDOP_LOG_DEBUG("%s: approach (%.2f, %.2f, %.2f) from %.0f cm not planned: %s", what.c_str(),
                      approach.x(), approach.y(), approach.z(), approach_m * 100, reason.c_str());
      if (first_reason.empty()) first_reason = reason;
      if (tilted && first_tilted_reason.empty()) first_tilted_reason = reason;
      if (session_.node().stopping()) break;
    }
    *why = what + ": ardop-motion: no approach of " + std::to_string(tried) +
           " planned; straight down: " + first_reason +
           (first_tilted_reason.empty() ? "" : "; the first tilted: " + first_tilted_reason);
    return std::nullopt;
  }

  // Executes a planned descent: the reach, then the line down to `bottom`
  // (re-planned from where the arm is).
  bool descend(const Descent& d, const std::vector<AllowedBox>& line_allowed,
               const std::string& what, std::string* why) {
    return run(d.reach, "over " + what, why) &&
           line_to(d.bottom, line_allowed, "down to " + what, why);
  }

  // Plans without moving: true and *out when ardop-motion planned it.
  bool plan_to(plan_request_t request, plan_response_t* out, std::string* reason) {
    request.arm = side_ == ArmSide::kLeft ? plan_request_t::ARM_LEFT : plan_request_t::ARM_RIGHT;
    request.velocity_scale = kVelocityScale;
    request.time_budget_s = kPlanBudget_s;
    const auto answer = session_.plan(request, kPlanTimeout_s, reason);
    if (!answer) return false;
    if (answer->error_code != plan_response_t::OK) {
      *reason = answer->error_message;
      return false;
    }
    *out = *answer;
    return true;
  }

  // rad, the arm's joints (s0..s5) at the trajectory's last point.
  std::optional<motion::JointVector> last_point(const joint_trajectory_t& trajectory) const {
    if (trajectory.num_points < 1) return std::nullopt;
    const std::vector<std::string> names = arm_joint_names();
    const std::vector<double>& last = trajectory.positions.back();
    motion::JointVector q;
    for (int k = 0; k < kArmJointCount; ++k) {
      const auto it =
          std::find(trajectory.joint_names.begin(), trajectory.joint_names.end(), names[k]);
      if (it == trajectory.joint_names.end()) return std::nullopt;
      q[k] = last[static_cast<size_t>(it - trajectory.joint_names.begin())];
    }
    return q;
  }

  // Executes a planned answer and waits for the controller to complete it.
  bool run(const plan_response_t& answer, const std::string& what, std::string* why) {
    const Execution done = session_.execute(answer.trajectory, answer.duration_s + 20.0);
    if (!done.ok()) {
      *why = what + ": " + to_string(done.state) + (done.why.empty() ? "" : ": " + done.why);
      return false;
    }
    ARDOP_LOG_INFO("%s: done in %.2f s (%d points, planning %.0f ms)", what.c_str(),
                   done.duration_s, answer.trajectory.num_points, answer.planning_time_s * 1e3);
    if (after_move_) after_move_(what);
    return true;
  }

  // A straight line of the end-effector to `position`, keeping its orientation
  // (the one the controller's joint estimate gives).
  bool line_to(const Eigen::Vector3d& position, const std::vector<AllowedBox>& allowed,
               const std::string& what, std::string* why) {
    const auto request = line_request(position, allowed, what, std::nullopt, why);
    return request && move(*request, what, why);
  }
  // start: plan from these joints (the end of a move planned before),
  // keeping their orientation; none: from where the arm is.
  std::optional<plan_request_t> line_request(const Eigen::Vector3d& position,
                                             const std::vector<AllowedBox>& allowed,
                                             const std::string& what,
                                             const std::optional<motion::JointVector>& start,
                                             std::string* why) const {
    motion::JointVector joints;
    if (start) {
      joints = *start;
    } else {
      const std::vector<double> q = session_.joint_positions(arm_joint_names());
      if (q.size() != kArmJointCount) {
        *why = what + ": no joint state of the arm";
        return std::nullopt;
      }
      for (int k = 0; k < kArmJointCount; ++k) joints[k] = q[k];
    }
    const Eigen::Quaterniond orientation(
        motion::ArmKinematics(robot_, side_).forward(joints).linear());
    plan_request_t request{};
    if (start) {
      request.use_start = true;
      for (int k = 0; k < kArmJointCount; ++k) request.start[k] = joints[k];
    }
    request.goal_type = plan_request_t::GOAL_CARTESIAN_LINE;
    for (int k = 0; k < 3; ++k) request.position[k] = position[k];
    request.orientation[0] = orientation.w();
    request.orientation[1] = orientation.x();
    request.orientation[2] = orientation.y();
    request.orientation[3] = orientation.z();
    allow(allowed, &request);
    return request;
  }

  Session& session_;
  const RobotDescription& robot_;
  const scene::Scene& scene_;
  BoardWatch& watch_;
  bool use_map_;
  double hand_over_wait_s_;
  double self_filter_padding_m_;
  ArmSide side_ = ArmSide::kLeft;
  std::function<void(const std::string&)> after_move_;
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

  // Holds an X token up, flat, near x_supply (up to kHandOffset_m off it and
  // turned up to kHandTurn_rad, as a hand would) until a gripper takes it.
  std::string present_x() {
    std::uniform_real_distribution<double> offset(-kHandOffset_m, kHandOffset_m),
        turn(-kHandTurn_rad, kHandTurn_rad);
    const Eigen::Vector3d at =
        scene_.x_supply->position + Eigen::Vector3d(offset(rng_), offset(rng_), 0.5 * offset(rng_));
    const std::string name = "x_token_" + std::to_string(next_++);
    place(name, sim_command_t::SHAPE_BOX,
          {scene_.tokens.x_side, scene_.tokens.x_side, scene_.tokens.thickness},
          scene_.tokens.x_mass, scene_.tokens.x_colour, at, turn(rng_), true);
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

// The scorer's per-move check (simulation only): after every motion of the
// arm during the robot's move, how far each token already on the board has
// moved by the true poses, logged with the motion that pushed it (so a
// disturbed token names its cause) and the largest kept for the game.
class MoveWatch {
 public:
  explicit MoveWatch(Session& session) : session_(session) {}

  // on_board: the tokens already there; carried: the X the robot is to take.
  void start(const std::vector<std::pair<std::string, int>>& on_board, const std::string& carried) {
    carried_ = carried;
    names_.clear();
    for (const auto& [name, cell] : on_board) names_.push_back(name);
    std::string ignored;
    active_ = session_.fresh_ground_truth(2.0, &ignored);
    if (active_) baseline_ = previous_ = *session_.ground_truth();
  }
  void stop() { active_ = false; }
  void after(const std::string& what) {
    std::string ignored;
    if (!active_ || !session_.fresh_ground_truth(2.0, &ignored)) return;
    const sim_ground_truth_t& now = *session_.ground_truth();
    if (const auto x = object_pose(now, carried_)) {
      const Eigen::Vector3d p = x->translation();
      const Eigen::Vector3d up = x->linear().col(2);
      ARDOP_LOG_DEBUG("after %s: %s truly at (%.3f, %.3f, %.3f), tilted %.0f degrees", what.c_str(),
                      carried_.c_str(), p.x(), p.y(), p.z(),
                      std::acos(std::min(1.0, std::fabs(up.z()))) * 180 / M_PI);
    }
    if (const auto step = largest_displacement(previous_, now, names_);
        step && step->distance_m > kDisturbLog_m) {
      ARDOP_LOG_WARN("%s pushed %s by %.1f mm (true pose)", what.c_str(), step->name.c_str(),
                     step->distance_m * 1e3);
    }
    if (const auto total = largest_displacement(baseline_, now, names_))
      largest_m_ = std::max(largest_m_, total->distance_m);
    previous_ = now;
  }
  // m, the most any token on the board moved during one robot move, over the game.
  double take_largest() { return std::exchange(largest_m_, 0.0); }

 private:
  Session& session_;
  bool active_ = false;
  std::vector<std::string> names_;
  std::string carried_;
  sim_ground_truth_t baseline_, previous_;
  double largest_m_ = 0.0;
};

struct GameResult {
  GameLoop loop;
  std::string error;
  double disturbed_m = 0.0;  // m, MoveWatch::take_largest
};

// One game. Returns its record; the error (if any) says what went wrong.
// opponent: the simulated human's choices (played through `human`), or null
// for a real human, whose moves are only seen.
GameResult play(Session& session, Robot& robot, SimulatedHuman& human, MoveWatch& watch_moves,
                Opponent* opponent, const scene::Scene& scene, Mark first) {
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
      await_move(
          game, opponent ? "the human's O in cell " + std::to_string(cell) : "the human's move",
          opponent ? kHumanMoveTimeout_s : kRealHumanTurn_s,
          [&] { return static_cast<double>(session.now_utime()) * 1e-6; },
          [&](double timeout_s, std::string* reason) {
            return robot.read_board(placed, timeout_s, reason);
          });
      continue;
    }
    // The robot's move: the X where vision sees it in the human's hand.
    const int cell = game.robot_cell();
    const std::string token = opponent ? human.present_x() : "";
    game.start_robot_move();
    if (opponent) watch_moves.start(on_board, token);
    std::optional<Eigen::Vector3d> x_at;
    if (!session.pause(0.2, &why) || !(x_at = robot.find_handed_x(&why)) ||
        !robot.place_x(cell, *x_at, &why)) {
      game.fail("placing X in cell " + std::to_string(cell) + ": " + why);
      watch_moves.stop();
      robot.recover();
      break;
    }
    watch_moves.stop();
    // The scorer: where did the X really end up, and is every other token
    // still in its cell (SIM_GROUND_TRUTH, scoring only)?
    // A real human's tokens are not scored (no ground truth on the robot).
    if (opponent) {
      on_board.emplace_back(token, cell);
      if (!session.fresh_ground_truth(5.0, &why)) {
        game.fail("the scorer has no SIM_GROUND_TRUTH: " + why);
        break;
      }
      const std::string problem =
          score_tokens(*session.ground_truth(), *scene.board, scene.tokens.thickness,
                       scene.x_supply->position, on_board);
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
  result.disturbed_m = watch_moves.take_largest();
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
  ExperimentProgram program("ardop-tictactoe",
                            "The paper's Tic-Tac-Toe (section 3.3): reads the board by "
                            "ardop-vision, plays X perfectly and places X tokens with the arm.");
  runtime::CommandLine& cli = program.cli();
  Options o;
  cli.add_option("--games", &o.games, "games to play (1..1000)");
  cli.add_option("--opponent", &o.opponent,
                 "the simulated human: random, perfect (seeded among its equally good moves) or "
                 "script:CELL,CELL,... (cells "
                 "row * 3 + col, row 0 nearest the robot, col 0 on its right); human: a "
                 "real one (on the robot: its moves are seen, it hands X over at x_supply)");
  cli.add_option("--first", &o.first, "who opens each game: human, robot or alternate");
  cli.add_option("--scene", &o.scene_path, "the scene (board, tokens, x_supply)");
  cli.add_option("--seed", &o.seed, "seed of the random opponent, the human's hand and the noise");
  cli.add_option("--camera-rate", &o.camera_rate_hz,
                 "Hz of the simulated Kinect with --sim (fewer frames: faster lock-step)",
                 runtime::NumberRange{1.0, 30.0});
  program.add_stack_options(/*record_and_snapshot=*/true);
  cli.add_flag("--ignore-map", &o.ignore_map,
               "plan the arm's moves without vision's OctoMap (diagnosis only: nothing then "
               "keeps the arm off the tokens on the board)");
  return program.run(argc, argv, [&](runtime::Node& node) -> int {
    if (o.games < 1 || o.games > 1000) throw runtime::StartupError("--games must be 1..1000");
    if (o.first != "human" && o.first != "robot" && o.first != "alternate")
      throw runtime::StartupError("--first must be human, robot or alternate");
    if (program.sim() && o.opponent == "human")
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

    SimStackOptions options;
    options.camera = true;
    options.camera_rate_hz = o.camera_rate_hz;
    options.scene = o.scene_path;
    options.seed = o.seed;
    const std::unique_ptr<SimStack> stack = program.start_stack(options);
    Session session(node, stack.get());
    BoardWatch watch;
    session.on_detections([&](const detections_t& d) { watch.on_detections(d); });
    std::string why;
    if (!wait_and_arm(session, stack.get(), {"ardop-controller", "ardop-motion", "ardop-vision"},
                      120.0, 20.0, &why)) {
      if (node.stopping()) return 0;
      ARDOP_LOG_ERROR("%s", why.c_str());
      return 1;
    }
    const vision::VisionConfig vision_config =
        vision::load_vision_config(vision::default_vision_config_path(cli.config_path()));
    Robot robot(session, scene, watch, !o.ignore_map, opponent ? 0.0 : kHandOverWait_s,
                vision_config.self_filter.padding_m);
    {
      // The contact allowed around the resting arm must not cover the X in the hand.
      const ArmSide supply_arm =
          scene.x_supply->arm == scene::Arm::kLeft ? ArmSide::kLeft : ArmSide::kRight;
      if (robot.rest_box(supply_arm).contains(scene.x_supply->position)) {
        ARDOP_LOG_ERROR(
            "x_supply lies where the resting arm's self-filter remnants are "
            "allowed to be touched: move it away from the arm's rest");
        return 1;
      }
    }
    MoveWatch watch_moves(session);
    robot.after_each_move([&](const std::string& what) { watch_moves.after(what); });
    // Up from the hanging start around vision's map: the straight joint path
    // ran the open hand into the table's near edge and the board's overhang
    // (in simulation the arm stalled 0.4 rad short of its rest while the
    // controller's estimate went on, so vision's self-filter, at the
    // estimate, mapped the stalled arm as an obstacle); the joint path only
    // if no plan is found.
    if (!robot.look_at_game(&why) || !(robot.rest(true, &why) || robot.rest(false, &why))) {
      if (node.stopping()) return 0;
      ARDOP_LOG_ERROR("%s", why.c_str());
      return 1;
    }
    SimulatedHuman human(session, scene, static_cast<uint64_t>(o.seed) * 7919 + 1);
    int won = 0, drawn = 0, lost = 0, errors = 0, played = 0;
    const auto wall_start = std::chrono::steady_clock::now();
    const int64_t sim_start = session.now_utime();
    for (int g = 1; g <= o.games && !node.stopping(); ++g) {
      const Mark first = o.first == "robot"       ? Mark::kX
                         : o.first == "alternate" ? (g % 2 ? Mark::kO : Mark::kX)
                                                  : Mark::kO;
      // A game that ended in a controller fault left it disarmed, the arm and
      // the head limp: clear the fault (a disarm clears what has gone), arm
      // again, back to the rest and the game view; if that fails, stop.
      const auto& status = session.controller_status();
      if (status && (!status->armed || status->faults != 0)) {
        ARDOP_LOG_WARN("before game %d: the controller is %s (faults 0x%x: %s): re-arming", g,
                       status->armed ? "armed" : "not armed", static_cast<unsigned>(status->faults),
                       status->fault_text.c_str());
        session.disarm();
        if (!session.pause(1.0, &why) || !session.arm(20.0, &why) ||
            !(robot.rest(true, &why) || robot.rest(false, &why)) || !robot.look_at_game(&why)) {
          if (node.stopping()) break;
          ARDOP_LOG_ERROR("cannot recover for game %d: %s", g, why.c_str());
          break;
        }
      }
      const GameResult result =
          play(session, robot, human, watch_moves, opponent.get(), scene, first);
      if (node.stopping()) break;
      ++played;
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
      if (opponent) {
        std::printf("  tokens on the board moved at most %.1f mm during the robot's moves\n",
                    result.disturbed_m * 1e3);
      }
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
    if (played < o.games) {
      std::printf("%d games not played (the stack could not recover): counted as errors\n",
                  o.games - played);
      errors += o.games - played;
    }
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
