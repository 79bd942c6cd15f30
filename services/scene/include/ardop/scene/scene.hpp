// The one scene model of the stack: what stands in front of the robot for the
// paper's experiments (config/scenes/*.yaml): the table, the ball, cup and
// handover stand of section 3.2, the Tic-Tac-Toe board with its O and X tokens
// and the point where the human hands over X tokens (section 3.3), the strip
// of section 3.1, and named boxes such as the obstacle cube of Fig. 8b. Every
// program that reads a scene (the demo, the planner's tests and benchmark, the
// simulator, vision, the experiments, ardop-workspace) uses this loader.
//
// Pure: text in, struct out, no file system beyond load_scene(). Strict: an
// unknown or duplicate key is a SceneError naming file, line and key.
//
// Frame: the base frame of the robot description (the neck base O_H0; x
// forward, y to the robot's left, z up). Lengths in metres, angles in rad,
// masses in kg, colours RGB 0..255. Objects that rest on the table are given
// by their x, y; their height follows from `table.top_z`.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ardop::scene {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using Rgb = std::array<int, 3>;  // 0..255 each

enum class Arm { kLeft = 0, kRight = 1 };
const char* arm_name(Arm arm);  // "left" or "right"

// The table: an axis-aligned slab whose top face is at top_z.
struct Table {
  double top_z = 0.0;                                // m, height of the top face
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // m, x y of the top's centre
  Eigen::Vector2d size = Eigen::Vector2d::Zero();    // m, extent along x and y
  double thickness = 0.0;                            // m, of the top slab
  Rgb colour{};
};

// The ball of section 3.2 (radius 3 cm in the paper).
struct Ball {
  std::string name = "ball";
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // m
  double radius = 0.0;                               // m
  double mass = 0.0;                                 // kg
  Rgb colour{};
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();  // gripper z while closing in, unit
};

// The cup of section 3.2 (radius 3.5 cm): an open cylinder standing on its base.
struct Cup {
  std::string name = "cup";
  Eigen::Vector3d base_center = Eigen::Vector3d::Zero();  // m, centre of the bottom face
  double radius = 0.0;                                    // m, of the rim
  double height = 0.0;                                    // m, base to rim
  double mass = 0.0;                                      // kg
  Rgb colour{};
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();  // to release the ball over it, unit
  Eigen::Vector3d rim_center() const { return base_center + Eigen::Vector3d(0, 0, height); }
};

// The handover stand of section 3.2: a column standing on the table, top at
// stand_top_z; the ball is set on it (its centre one radius above the top).
struct HandoverStand {
  std::string name = "handover_stand";
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // m, x y of the column's axis
  Eigen::Vector2d size = Eigen::Vector2d::Zero();    // m, column cross-section along x y
  double stand_top_z = 0.0;                          // m
  Rgb colour{};
  Eigen::Vector3d approach_left = -Eigen::Vector3d::UnitZ();   // left gripper z, unit
  Eigen::Vector3d approach_right = -Eigen::Vector3d::UnitZ();  // right gripper z, unit
};

// The Tic-Tac-Toe board of section 3.3 (29.7 x 42.0 cm, 3 x 3 cells of
// 13 x 9 cm) lying on the table. Board frame: origin at the board's centre
// on its top face, x and y rotated by `yaw` about the base z axis. Cell
// (row, col): row along the board's x (row 0 nearest the robot when yaw = 0),
// col along its y (col 0 at -y, the robot's right, when yaw = 0).
struct Board {
  static constexpr int kRows = 3;
  static constexpr int kCols = 3;
  Eigen::Vector2d center = Eigen::Vector2d::Zero();     // m, x y in the base frame
  double yaw = 0.0;                                     // rad, about base z
  Eigen::Vector2d size = Eigen::Vector2d::Zero();       // m, along board x, y
  Eigen::Vector2d cell_size = Eigen::Vector2d::Zero();  // m, along board x, y
  double thickness = 0.0;                               // m
  double line_width = 0.0;                              // m, of the grid lines
  Rgb colour{};
  Rgb line_colour{};
  double top_z = 0.0;  // m, top face: table.top_z + thickness (derived)
  // The arm that places X tokens in each cell, [row][col] (from the file, or
  // the arm on the cell's side of the sagittal plane, left on the plane).
  std::array<std::array<Arm, kCols>, kRows> serving_arm{};

  // Centre of a cell on the board's top face, base frame.
  Eigen::Vector3d cell_center(int row, int col) const;
  // A point given in the board frame (x, y on the top face), in the base frame.
  Eigen::Vector3d to_base(const Eigen::Vector2d& board_xy) const;
};

enum class TokenType { kO, kX };

// The token shapes: O a disc of 3.5 cm radius, X cut from a 3 cm square.
struct TokenShapes {
  double o_radius = 0.0;   // m
  double x_side = 0.0;     // m
  double thickness = 0.0;  // m, both kinds
  double o_mass = 0.0;     // kg
  double x_mass = 0.0;     // kg
  Rgb o_colour{};
  Rgb x_colour{};
};

// A token lying in a board cell at the start of the scene.
struct PlacedToken {
  TokenType type = TokenType::kO;
  int row = 0;
  int col = 0;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // m, centre of the token (derived)
};

// Where the human hands the robot an X token (section 3.3): the token's
// centre, held flat, and how the serving arm's gripper comes to it.
struct TokenSupply {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();    // m, token centre
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();  // gripper z, unit
  Arm arm = Arm::kLeft;                                  // the arm that takes it
};

// The rectangular strip of section 3.1, lying on the table, whose size the
// localisation experiment measures from its four corners.
struct Strip {
  std::string name = "strip";
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // m, x y in the base frame
  double yaw = 0.0;                                  // rad, about base z
  Eigen::Vector2d size = Eigen::Vector2d::Zero();    // m, along its own x, y
  double thickness = 0.0;                            // m
  Rgb colour{};
  double top_z = 0.0;  // m, table.top_z + thickness (derived)
  // Corners on the top face, base frame, counter-clockwise seen from above.
  std::array<Eigen::Vector3d, 4> corners() const;
};

// A named axis-aligned box (e.g. the obstacle cube of Fig. 8b). mass 0: fixed.
struct Box {
  std::string name;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d size = Eigen::Vector3d::Zero();    // m, full extents along x y z
  double mass = 0.0;                                 // kg, 0 = fixed in the world
  Rgb colour{};
};

// A planning task for benchmarks and tests: one arm, a start and a box of goals.
struct PlanningTask {
  Arm arm = Arm::kLeft;
  Eigen::Vector3d start_position = Eigen::Vector3d::Zero();  // m, end-effector
  Eigen::Vector3d goal_min = Eigen::Vector3d::Zero();        // m
  Eigen::Vector3d goal_max = Eigen::Vector3d::Zero();        // m
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();      // gripper z, unit
};

struct Scene {
  std::string source;  // file (or name) it was read from
  std::string name;
  double octomap_resolution_m = 0.01;  // m, voxel size when the scene becomes a map
  double approach_height_m = 0.04;     // m back along the approach where it starts
  std::optional<Table> table;
  std::optional<Ball> ball;
  std::optional<Cup> cup;
  std::optional<HandoverStand> handover;
  std::optional<Board> board;
  TokenShapes tokens;  // meaningful when a board or tokens are present
  std::vector<PlacedToken> placed_tokens;
  std::optional<TokenSupply> x_supply;
  std::optional<Strip> strip;
  std::vector<Box> boxes;
  std::optional<PlanningTask> task;

  // Ball centre when it rests on the stand (one radius above stand_top_z).
  // Needs a ball and a handover stand; throws SceneError otherwise.
  Eigen::Vector3d handover_point() const;
};

// Parses scene text. `source` names the file in errors. Throws SceneError.
Scene parse_scene(const std::string& yaml_text, const std::string& source);
// Reads and parses a scene file. Throws SceneError.
Scene load_scene(const std::string& path);

// The static obstacles of a scene as axis-aligned boxes, as a depth camera's
// map would hold them: the table top, the handover stand column, the cup
// (its bounding box) and every box, in that order. Not the ball, not the
// board and tokens (too thin to plan around: they are part of the table top).
std::vector<Box> obstacle_boxes(const Scene& scene);

}  // namespace ardop::scene
